(define (domain kitchen)
  (:requirements :strips)
  (:constants counter)
  (:predicates (at ?r ?l))
  (:action go-home
    :parameters (?r)
    :precondition (at ?r counter)
    :effect (and (at ?r home) (not (at ?r counter)))))
