(define (domain kitchen)
  (:requirements :strips)
  (:predicates (at ?r ?l))
  (:action move
    :parameters (?r ?from ?to)
    :precondition (and (at ?r ?from) (road ?from ?to))
    :effect (and (at ?r ?to) (not (at ?r ?from)))))
