(define (domain kitchen)
  (:requirements :strips)
  (:predicates (at ?r ?l))
  (:action move :parameters (?r ?a ?r) :precondition (at ?r ?a) :effect (at ?r ?a)))
