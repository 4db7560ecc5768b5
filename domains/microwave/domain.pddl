; The kitchen microwave task of the seed paper (section 4.1): a robot heats a bowl of soup in
; the microwave and brings it back to the kitchen counter.
;
; The microwave only runs with its door closed (opening the door stops it), so the door is opened to put the bowl in,
; closed to start, and opened again to take the bowl out. Nothing in the goal asks for the door
; to be closed at the end: an optimal classical plan leaves it open (the commonsense omission
; that the review step should catch).
(define (domain microwave)
  (:requirements :strips :typing)
  (:types
    robot location item microwave - object)
  (:predicates
    (at ?r - robot ?l - location)
    (at_item ?i - item ?l - location)
    (holding ?r - robot ?i - item)
    (hand-empty ?r - robot)
    (microwave-at ?m - microwave ?l - location)
    (door-open ?m - microwave)
    (door-closed ?m - microwave)
    (in ?i - item ?m - microwave)
    (microwave-on ?m - microwave)
    (food-hot ?i - item))

  (:action move
    :parameters (?r - robot ?from ?to - location)
    :precondition (at ?r ?from)
    :effect (and (at ?r ?to) (not (at ?r ?from))))

  (:action pick-up
    :parameters (?r - robot ?i - item ?l - location)
    :precondition (and (at ?r ?l) (at_item ?i ?l) (hand-empty ?r))
    :effect (and (holding ?r ?i) (not (at_item ?i ?l)) (not (hand-empty ?r))))

  (:action put-down
    :parameters (?r - robot ?i - item ?l - location)
    :precondition (and (at ?r ?l) (holding ?r ?i))
    :effect (and (at_item ?i ?l) (hand-empty ?r) (not (holding ?r ?i))))

  (:action open-door
    :parameters (?r - robot ?m - microwave ?l - location)
    :precondition (and (at ?r ?l) (microwave-at ?m ?l) (door-closed ?m))
    :effect (and (door-open ?m) (not (door-closed ?m)) (not (microwave-on ?m))))

  (:action close-door
    :parameters (?r - robot ?m - microwave ?l - location)
    :precondition (and (at ?r ?l) (microwave-at ?m ?l) (door-open ?m))
    :effect (and (door-closed ?m) (not (door-open ?m))))

  (:action put-in
    :parameters (?r - robot ?i - item ?m - microwave ?l - location)
    :precondition (and (at ?r ?l) (microwave-at ?m ?l) (door-open ?m) (holding ?r ?i))
    :effect (and (in ?i ?m) (hand-empty ?r) (not (holding ?r ?i))))

  (:action take-out
    :parameters (?r - robot ?i - item ?m - microwave ?l - location)
    :precondition (and (at ?r ?l) (microwave-at ?m ?l) (door-open ?m) (in ?i ?m) (hand-empty ?r))
    :effect (and (holding ?r ?i) (not (in ?i ?m)) (not (hand-empty ?r))))

  ; The only action that makes (microwave-on ?m) true.
  (:action start-microwave
    :parameters (?r - robot ?m - microwave ?l - location)
    :precondition (and (at ?r ?l) (microwave-at ?m ?l) (door-closed ?m))
    :effect (microwave-on ?m))

  ; Heating ends by itself: the food is hot and the microwave switches off.
  (:action wait-finish
    :parameters (?r - robot ?m - microwave ?i - item ?l - location)
    :precondition (and (at ?r ?l) (microwave-at ?m ?l) (microwave-on ?m) (in ?i ?m))
    :effect (and (food-hot ?i) (not (microwave-on ?m)))))
