; A clinic with two porters: each walks between wards along corridors, carries one thing at a
; time, and can hand it to the other porter in the same ward. Supply cabinets open and close;
; a ward's blinds can be raised; only labelled things go into a
; cabinet, and a label stays on.
;
; Optimal plans leave cabinets open and blinds raised, and leave a borrowed trolley where it was
; last used: the omissions a person would notice. Where each porter stands and what it carries
; are the porters' own state.
(define (domain porters)
  (:requirements :strips :typing :negative-preconditions)
  (:types
    porter ward thing cabinet - object
    trolley - thing)
  (:predicates
    (at ?p - porter ?w - ward)
    (corridor ?w - ward ?v - ward)
    (free ?p - porter)
    (carries ?p - porter ?t - thing)
    (placed ?t - thing ?w - ward)
    (stored ?t - thing ?c - cabinet)
    (cabinet-in ?c - cabinet ?w - ward)
    (cabinet-open ?c - cabinet)
    (blinds-up ?w - ward)
    (bulky ?t - thing)
    (labelled ?t - thing))

  (:action walk
    :parameters (?p - porter ?from - ward ?to - ward)
    :precondition (and (at ?p ?from) (corridor ?from ?to))
    :effect (and (at ?p ?to) (not (at ?p ?from))))

  (:action open-cabinet
    :parameters (?p - porter ?c - cabinet ?w - ward)
    :precondition (and (at ?p ?w) (cabinet-in ?c ?w) (not (cabinet-open ?c)))
    :effect (cabinet-open ?c))

  (:action close-cabinet
    :parameters (?p - porter ?c - cabinet ?w - ward)
    :precondition (and (at ?p ?w) (cabinet-in ?c ?w) (cabinet-open ?c))
    :effect (not (cabinet-open ?c)))

  (:action raise-blinds
    :parameters (?p - porter ?w - ward)
    :precondition (and (at ?p ?w) (not (blinds-up ?w)))
    :effect (blinds-up ?w))

  (:action lower-blinds
    :parameters (?p - porter ?w - ward)
    :precondition (and (at ?p ?w) (blinds-up ?w))
    :effect (not (blinds-up ?w)))

  (:action pick-up
    :parameters (?p - porter ?t - thing ?w - ward)
    :precondition (and (at ?p ?w) (placed ?t ?w) (free ?p) (not (bulky ?t)))
    :effect (and (carries ?p ?t) (not (placed ?t ?w)) (not (free ?p))))

  ; Bulky things are picked up onto a trolley standing in the ward.
  (:action load-bulky
    :parameters (?p - porter ?t - thing ?y - trolley ?w - ward)
    :precondition (and (at ?p ?w) (placed ?t ?w) (bulky ?t) (placed ?y ?w) (free ?p))
    :effect (and (carries ?p ?t) (not (placed ?t ?w)) (not (free ?p))))

  (:action set-down
    :parameters (?p - porter ?t - thing ?w - ward)
    :precondition (and (at ?p ?w) (carries ?p ?t))
    :effect (and (placed ?t ?w) (free ?p) (not (carries ?p ?t))))

  (:action take-from-cabinet
    :parameters (?p - porter ?t - thing ?c - cabinet ?w - ward)
    :precondition (and (at ?p ?w) (cabinet-in ?c ?w) (cabinet-open ?c) (stored ?t ?c) (free ?p))
    :effect (and (carries ?p ?t) (not (stored ?t ?c)) (not (free ?p))))

  (:action store
    :parameters (?p - porter ?t - thing ?c - cabinet ?w - ward)
    :precondition (and (at ?p ?w) (cabinet-in ?c ?w) (cabinet-open ?c) (carries ?p ?t)
                       (labelled ?t))
    :effect (and (stored ?t ?c) (free ?p) (not (carries ?p ?t))))

  (:action hand-over
    :parameters (?p - porter ?q - porter ?t - thing ?w - ward)
    :precondition (and (at ?p ?w) (at ?q ?w) (carries ?p ?t) (free ?q))
    :effect (and (carries ?q ?t) (free ?p) (not (carries ?p ?t)) (not (free ?q))))

  ; Labels are written in daylight.
  (:action label
    :parameters (?p - porter ?t - thing ?w - ward)
    :precondition (and (at ?p ?w) (placed ?t ?w) (blinds-up ?w))
    :effect (labelled ?t)))
