; A house: a robot moves between rooms, and every action names the room it happens in. Rooms
; have lights (nothing can be found in a dark room), rooms are joined by doors, and the front door
; is guarded by an alarm that must be disarmed before it opens and can only be armed again with
; the door closed. Things on a high shelf need the step ladder standing in the room.
;
; Optimal plans switch lights on and leave them on, open doors and leave them open, disarm the
; alarm and leave it so, and leave the ladder where it was last used: the omissions a person
; would notice. Wiping a surface cannot be undone and is never one.
(define (domain house)
  (:requirements :strips :typing :negative-preconditions)
  (:types
    robot room thing door alarm - object
    ladder - thing)
  (:predicates
    (at ?r - robot ?x - room)
    (link ?d - door ?x - room ?y - room)
    (door-open ?d - door)
    (light-on ?x - room)
    (lies ?t - thing ?x - room)
    (high ?t - thing)
    (carrying ?r - robot ?t - thing)
    (empty-handed ?r - robot)
    (guarded ?d - door)
    (guards ?a - alarm ?d - door)
    (keypad-in ?a - alarm ?x - room)
    (alarm-armed ?a - alarm)
    (wiped ?x - room))

  (:action go
    :parameters (?r - robot ?d - door ?from - room ?to - room)
    :precondition (and (at ?r ?from) (link ?d ?from ?to) (door-open ?d))
    :effect (and (at ?r ?to) (not (at ?r ?from))))

  (:action open-door
    :parameters (?r - robot ?d - door ?x - room ?y - room)
    :precondition (and (at ?r ?x) (link ?d ?x ?y) (not (guarded ?d)) (not (door-open ?d)))
    :effect (door-open ?d))

  ; A guarded door opens only with its alarm disarmed.
  (:action open-guarded-door
    :parameters (?r - robot ?d - door ?a - alarm ?x - room ?y - room)
    :precondition (and (at ?r ?x) (link ?d ?x ?y) (guards ?a ?d) (not (alarm-armed ?a))
                       (not (door-open ?d)))
    :effect (door-open ?d))

  (:action close-door
    :parameters (?r - robot ?d - door ?x - room ?y - room)
    :precondition (and (at ?r ?x) (link ?d ?x ?y) (door-open ?d))
    :effect (not (door-open ?d)))

  (:action switch-on
    :parameters (?r - robot ?x - room)
    :precondition (and (at ?r ?x) (not (light-on ?x)))
    :effect (light-on ?x))

  (:action switch-off
    :parameters (?r - robot ?x - room)
    :precondition (and (at ?r ?x) (light-on ?x))
    :effect (not (light-on ?x)))

  (:action disarm
    :parameters (?r - robot ?a - alarm ?x - room)
    :precondition (and (at ?r ?x) (keypad-in ?a ?x) (alarm-armed ?a))
    :effect (not (alarm-armed ?a)))

  (:action arm
    :parameters (?r - robot ?a - alarm ?d - door ?x - room)
    :precondition (and (at ?r ?x) (keypad-in ?a ?x) (guards ?a ?d) (not (door-open ?d))
                       (not (alarm-armed ?a)))
    :effect (alarm-armed ?a))

  (:action take
    :parameters (?r - robot ?t - thing ?x - room)
    :precondition (and (at ?r ?x) (lies ?t ?x) (light-on ?x) (empty-handed ?r) (not (high ?t)))
    :effect (and (carrying ?r ?t) (not (lies ?t ?x)) (not (empty-handed ?r))))

  (:action take-high
    :parameters (?r - robot ?t - thing ?l - ladder ?x - room)
    :precondition (and (at ?r ?x) (lies ?t ?x) (high ?t) (lies ?l ?x) (light-on ?x)
                       (empty-handed ?r))
    :effect (and (carrying ?r ?t) (not (lies ?t ?x)) (not (empty-handed ?r))))

  (:action drop
    :parameters (?r - robot ?t - thing ?x - room)
    :precondition (and (at ?r ?x) (carrying ?r ?t))
    :effect (and (lies ?t ?x) (empty-handed ?r) (not (carrying ?r ?t)) (not (high ?t))))

  (:action wipe
    :parameters (?r - robot ?x - room)
    :precondition (and (at ?r ?x) (light-on ?x) (empty-handed ?r))
    :effect (wiped ?x)))
