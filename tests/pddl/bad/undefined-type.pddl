(define (domain kitchen)
  (:requirements :typing)
  (:types robot location)
  (:predicates (at ?r - robot ?l - place)))
