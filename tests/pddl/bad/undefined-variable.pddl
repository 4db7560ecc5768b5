(define (domain kitchen)
  (:requirements :strips)
  (:predicates (at ?r ?l))
  (:action move
    :parameters (?r ?from)
    :precondition (at ?r ?from)
    :effect (and (at ?r ?to) (not (at ?r ?from)))))
