; Tidy the table: a one-armed robot carries the cup and the plate from the dining table to the
; open kitchen shelf. There is no door, lid or appliance to leave changed: the optimal plan is
; commonsense-OK as it is (what the review step must NOT flag). The only facts the plan changes
; that the goal does not name are the robot's own position and the items' old places.
(define (domain tidy-table)
  (:requirements :strips :typing :negative-preconditions :equality)
  (:types
    robot location item - object)
  (:predicates
    (at ?r - robot ?l - location)
    (at_item ?i - item ?l - location)
    (holding ?r - robot ?i - item)
    (hand-empty ?r - robot))

  (:action move
    :parameters (?r - robot ?from ?to - location)
    :precondition (and (at ?r ?from) (not (= ?from ?to)))
    :effect (and (at ?r ?to) (not (at ?r ?from))))

  (:action pick-up
    :parameters (?r - robot ?i - item ?l - location)
    :precondition (and (at ?r ?l) (at_item ?i ?l) (hand-empty ?r))
    :effect (and (holding ?r ?i) (not (at_item ?i ?l)) (not (hand-empty ?r))))

  (:action put-down
    :parameters (?r - robot ?i - item ?l - location)
    :precondition (and (at ?r ?l) (holding ?r ?i))
    :effect (and (at_item ?i ?l) (hand-empty ?r) (not (holding ?r ?i)))))
