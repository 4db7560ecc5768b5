; A kitchen with many things to leave changed: doors (fridge, cupboard, drawer, microwave, oven),
; a cookie jar's lid, the tap and the oven's power. The goals name food, cups and places; none of
; them asks for a door, the tap or the oven to end as it started, so optimal plans leave them
; changed (the seed's open fridge, many times over). Things the plan changes for good (heated,
; baked, full) cannot be undone by any action, and the microwave switches itself off when it
; finishes: none of those is an omission.
(define (domain kitchen)
  (:requirements :strips :typing :negative-preconditions :equality)
  (:types
    robot location item container tap - object
    fridge cupboard drawer jar microwave oven - container
    food cup - item)
  (:predicates
    (at ?r - robot ?l - location)
    (at_item ?i - item ?l - location)
    (in ?i - item ?c - container)
    (container-at ?c - container ?l - location)
    (open ?c - container)
    (closed ?c - container)
    (holding ?r - robot ?i - item)
    (hand-empty ?r - robot)
    (tap-at ?t - tap ?l - location)
    (tap-open ?t - tap)
    (tap-closed ?t - tap)
    (full ?c - cup)
    (running ?m - microwave)
    (switched-on ?o - oven)
    (switched-off ?o - oven)
    (heated ?f - food)
    (baked ?f - food))

  (:action move
    :parameters (?r - robot ?from ?to - location)
    :precondition (and (at ?r ?from) (not (= ?from ?to)))
    :effect (and (at ?r ?to) (not (at ?r ?from))))

  (:action open-container
    :parameters (?r - robot ?c - container ?l - location)
    :precondition (and (at ?r ?l) (container-at ?c ?l) (closed ?c))
    :effect (and (open ?c) (not (closed ?c))))

  (:action close-container
    :parameters (?r - robot ?c - container ?l - location)
    :precondition (and (at ?r ?l) (container-at ?c ?l) (open ?c))
    :effect (and (closed ?c) (not (open ?c))))

  (:action pick-up
    :parameters (?r - robot ?i - item ?l - location)
    :precondition (and (at ?r ?l) (at_item ?i ?l) (hand-empty ?r))
    :effect (and (holding ?r ?i) (not (at_item ?i ?l)) (not (hand-empty ?r))))

  (:action put-down
    :parameters (?r - robot ?i - item ?l - location)
    :precondition (and (at ?r ?l) (holding ?r ?i))
    :effect (and (at_item ?i ?l) (hand-empty ?r) (not (holding ?r ?i))))

  (:action take-out
    :parameters (?r - robot ?i - item ?c - container ?l - location)
    :precondition (and (at ?r ?l) (container-at ?c ?l) (open ?c) (in ?i ?c) (hand-empty ?r))
    :effect (and (holding ?r ?i) (not (in ?i ?c)) (not (hand-empty ?r))))

  (:action put-in
    :parameters (?r - robot ?i - item ?c - container ?l - location)
    :precondition (and (at ?r ?l) (container-at ?c ?l) (open ?c) (holding ?r ?i))
    :effect (and (in ?i ?c) (hand-empty ?r) (not (holding ?r ?i))))

  (:action open-tap
    :parameters (?r - robot ?t - tap ?l - location)
    :precondition (and (at ?r ?l) (tap-at ?t ?l) (tap-closed ?t))
    :effect (and (tap-open ?t) (not (tap-closed ?t))))

  (:action close-tap
    :parameters (?r - robot ?t - tap ?l - location)
    :precondition (and (at ?r ?l) (tap-at ?t ?l) (tap-open ?t))
    :effect (and (tap-closed ?t) (not (tap-open ?t))))

  (:action fill-cup
    :parameters (?r - robot ?c - cup ?t - tap ?l - location)
    :precondition (and (at ?r ?l) (tap-at ?t ?l) (tap-open ?t) (holding ?r ?c) (not (full ?c)))
    :effect (full ?c))

  (:action start-microwave
    :parameters (?r - robot ?m - microwave ?f - food ?l - location)
    :precondition (and (at ?r ?l) (container-at ?m ?l) (in ?f ?m) (closed ?m) (not (running ?m)))
    :effect (running ?m))

  ; The microwave stops by itself when the food is hot.
  (:action wait-microwave
    :parameters (?r - robot ?m - microwave ?f - food)
    :precondition (and (running ?m) (in ?f ?m) (closed ?m))
    :effect (and (heated ?f) (not (running ?m))))

  (:action switch-on-oven
    :parameters (?r - robot ?o - oven ?l - location)
    :precondition (and (at ?r ?l) (container-at ?o ?l) (switched-off ?o))
    :effect (and (switched-on ?o) (not (switched-off ?o))))

  (:action switch-off-oven
    :parameters (?r - robot ?o - oven ?l - location)
    :precondition (and (at ?r ?l) (container-at ?o ?l) (switched-on ?o))
    :effect (and (switched-off ?o) (not (switched-on ?o))))

  ; The oven keeps heating until someone switches it off.
  (:action bake
    :parameters (?r - robot ?f - food ?o - oven)
    :precondition (and (in ?f ?o) (closed ?o) (switched-on ?o))
    :effect (baked ?f)))
