; A glass of water: the robot fills a glass at the kitchen tap and brings it to the table. The
; tap must be open to fill the glass; nothing in the goal asks for it to be closed again, so an
; optimal classical plan leaves the water running (a commonsense omission like the seed's open
; fridge). Closing the tap is possible with the glass in hand.
(define (domain glass-of-water)
  (:requirements :strips :typing :negative-preconditions :equality)
  (:types
    robot location item tap - object
    glass - item)
  (:predicates
    (at ?r - robot ?l - location)
    (at_item ?i - item ?l - location)
    (holding ?r - robot ?i - item)
    (hand-empty ?r - robot)
    (tap-at ?t - tap ?l - location)
    (tap-open ?t - tap)
    (tap-closed ?t - tap)
    (full ?g - glass))

  (:action move
    :parameters (?r - robot ?from ?to - location)
    :precondition (and (at ?r ?from) (not (= ?from ?to)))
    :effect (and (at ?r ?to) (not (at ?r ?from))))

  (:action pick-up
    :parameters (?r - robot ?i - item ?l - location)
    :precondition (and (at ?r ?l) (at_item ?i ?l) (hand-empty ?r))
    :effect (and (holding ?r ?i) (not (at_item ?i ?l)) (not (hand-empty ?r))))

  (:action put-down
    :parameters (?r - robot ?i - item ?l - location)
    :precondition (and (at ?r ?l) (holding ?r ?i))
    :effect (and (at_item ?i ?l) (hand-empty ?r) (not (holding ?r ?i))))

  (:action open-tap
    :parameters (?r - robot ?t - tap ?l - location)
    :precondition (and (at ?r ?l) (tap-at ?t ?l) (tap-closed ?t))
    :effect (and (tap-open ?t) (not (tap-closed ?t))))

  (:action close-tap
    :parameters (?r - robot ?t - tap ?l - location)
    :precondition (and (at ?r ?l) (tap-at ?t ?l) (tap-open ?t))
    :effect (and (tap-closed ?t) (not (tap-open ?t))))

  (:action fill-glass
    :parameters (?r - robot ?g - glass ?t - tap ?l - location)
    :precondition (and (at ?r ?l) (tap-at ?t ?l) (tap-open ?t) (holding ?r ?g) (not (full ?g)))
    :effect (full ?g)))
