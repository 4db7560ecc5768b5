(define (domain kitchen)
  (:requirements :typing)
  (:types robot location item - object bowl - item)
  (:constants counter - location panda - robot)
  (:predicates (near ?x - (either item location) ?l - location))
  (:action look
    :parameters (?b - bowl)
    :precondition (near ?b counter)
    :effect (near panda counter)))
