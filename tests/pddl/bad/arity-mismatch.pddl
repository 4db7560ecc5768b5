(define (domain kitchen)
  (:requirements :strips)
  (:predicates (at ?r ?l))
  (:action move
    :parameters (?r ?from ?to)
    :precondition (at ?r)
    :effect (and (at ?r ?to) (not (at ?r ?from)))))
