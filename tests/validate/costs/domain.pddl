; Fixture: action costs, as numbers and as static functions of the initial state.
(define (domain delivery-costs)
  (:requirements :strips :typing :action-costs)
  (:types place truck - object)
  (:predicates
    (at ?t - truck ?p - place)
    (road ?a ?b - place)
    (loaded ?t - truck))
  (:functions
    (total-cost) - number
    (road-length ?a ?b - place) - number)
  (:action drive
    :parameters (?t - truck ?a ?b - place)
    :precondition (and (at ?t ?a) (road ?a ?b))
    :effect (and (at ?t ?b) (not (at ?t ?a)) (increase (total-cost) (road-length ?a ?b))))
  (:action load
    :parameters (?t - truck ?p - place)
    :precondition (at ?t ?p)
    :effect (and (loaded ?t) (increase (total-cost) 3)))
  ; Free: no cost effect in a domain with action costs costs 0.
  (:action honk
    :parameters (?t - truck)
    :precondition (and)
    :effect (and)))
