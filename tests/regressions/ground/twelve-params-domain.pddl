;; A 12-parameter action over 30 objects: 30^12 instances. Grounding must stop with
;; "too large" while enumerating, naming the action and its parameter domains.
(define (domain twelve-params)
  (:requirements :strips :typing)
  (:types obj)
  (:predicates (p ?x - obj) (done))
  (:action wide
    :parameters (?v0 ?v1 ?v2 ?v3 ?v4 ?v5 ?v6 ?v7 ?v8 ?v9 ?v10 ?v11 - obj)
    :precondition (p ?v0)
    :effect (done)))
