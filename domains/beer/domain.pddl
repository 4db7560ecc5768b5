; The beer-from-fridge task of the seed paper (section 4.2): open a beer from the fridge and
; place it on the table.
;
; The fridge door has two facts, (fridge-open) and (fridge-closed). The goal asks only for the
; bottle to be open and on the table, so an optimal classical plan (7 steps) never closes the
; fridge again. Closing it is always possible at the fridge, whatever the robot holds, so the
; seed's 8-step plan (close-fridge right after pick-up-beer) exists. As in the seed, the bottle
; opener cannot be put back: put-down only takes bottles.
(define (domain beer)
  (:requirements :strips :typing :negative-preconditions :equality)
  (:types
    robot location item - object
    tool bottle - item)
  (:constants fridge - location)
  (:predicates
    (at ?r - robot ?l - location)
    (item-at ?i - item ?l - location)
    (in-fridge ?b - bottle)
    (holding ?r - robot ?i - item)
    (fridge-open)
    (fridge-closed)
    (bottle-open ?b - bottle))

  (:action pick-up-tool
    :parameters (?r - robot ?t - tool ?l - location)
    :precondition (and (at ?r ?l) (item-at ?t ?l))
    :effect (and (holding ?r ?t) (not (item-at ?t ?l))))

  (:action move
    :parameters (?r - robot ?from ?to - location)
    :precondition (and (at ?r ?from) (not (= ?from ?to)))
    :effect (and (at ?r ?to) (not (at ?r ?from))))

  (:action open-fridge
    :parameters (?r - robot)
    :precondition (and (at ?r fridge) (fridge-closed))
    :effect (and (fridge-open) (not (fridge-closed))))

  (:action close-fridge
    :parameters (?r - robot)
    :precondition (and (at ?r fridge) (fridge-open))
    :effect (and (fridge-closed) (not (fridge-open))))

  (:action pick-up-beer
    :parameters (?r - robot ?b - bottle)
    :precondition (and (at ?r fridge) (fridge-open) (in-fridge ?b))
    :effect (and (holding ?r ?b) (not (in-fridge ?b))))

  (:action open-bottle
    :parameters (?r - robot ?b - bottle ?t - tool)
    :precondition (and (holding ?r ?b) (holding ?r ?t) (not (bottle-open ?b)))
    :effect (bottle-open ?b))

  (:action put-down
    :parameters (?r - robot ?b - bottle ?l - location)
    :precondition (and (at ?r ?l) (holding ?r ?b))
    :effect (and (item-at ?b ?l) (not (holding ?r ?b)))))
