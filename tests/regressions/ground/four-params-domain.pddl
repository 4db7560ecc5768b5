;; A 4-parameter action over 60 objects: 60^4 = 12,960,000 instances, past the grounder's
;; limit. It must say "too large" fast and with little memory.
(define (domain four-params)
  (:requirements :strips :typing)
  (:types obj)
  (:predicates (p ?x - obj) (done))
  (:action quad
    :parameters (?a ?b ?c ?d - obj)
    :precondition (and (p ?a) (p ?b) (p ?c) (p ?d))
    :effect (done)))
