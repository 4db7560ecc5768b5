(define (domain kitchen)
  (:predicates (at ?r ?l))
  (:action move
    :parameters (?r ?from ?to)
    :precondition (and (at ?r
