(define (domain kitchen)
  (:requirements :typing)
  (:types robot location item - object)
  (:predicates (at ?r - robot ?l - location) (item-at ?i - item ?l - location))
  (:action move
    :parameters (?r - robot ?from ?to - location)
    :precondition (at ?r ?from)
    :effect (and (item-at ?r ?to) (not (at ?r ?from)))))
