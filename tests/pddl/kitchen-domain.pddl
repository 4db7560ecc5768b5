; A small typed kitchen domain: the base the problem cases of the bad-input corpus are checked against.
(define (domain kitchen)
  (:requirements :strips :typing :negative-preconditions :action-costs)
  (:types
    robot location - object
    item appliance - object
    bowl - item)
  (:constants counter - location)
  (:predicates
    (at ?r - robot ?l - location)
    (item-at ?i - item ?l - location)
    (holding ?r - robot ?i - item)
    (hand-empty ?r - robot)
    (hot ?i - item))
  (:functions (total-cost) - number)
  (:action move
    :parameters (?r - robot ?from ?to - location)
    :precondition (and (at ?r ?from))
    :effect (and (at ?r ?to) (not (at ?r ?from)) (increase (total-cost) 1)))
  (:action pick
    :parameters (?r - robot ?i - item ?l - location)
    :precondition (and (at ?r ?l) (item-at ?i ?l) (hand-empty ?r))
    :effect (and (holding ?r ?i) (not (item-at ?i ?l)) (not (hand-empty ?r))
                 (increase (total-cost) 1))))
