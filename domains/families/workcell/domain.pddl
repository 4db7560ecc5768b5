; A workcell: an arm bolted to a bench, with no location of its own, every action naming it.
; Tools live in a drawer; parts arrive on the input tray and leave on the output tray. Drilling
; needs the coolant valve's handle turned and the drill bit oiled.
;
; Optimal plans leave the drawer open, the coolant handle turned and the drill wherever it was
; put down: the omissions a person would notice. Oiling a bit and drilling a part cannot be
; undone and are never omissions; what the arm grasps is its own state.
(define (domain workcell)
  (:requirements :strips :typing :negative-preconditions)
  (:types
    arm thing spot drawer valve - object
    part tool - thing)
  (:predicates
    (grasping ?a - arm ?t - thing)
    (idle ?a - arm)
    (on ?t - thing ?s - spot)
    (in-drawer ?t - thing ?d - drawer)
    (drawer-open ?d - drawer)
    (handle-turned ?v - valve)
    (bit ?t - tool)
    (oiled ?t - tool)
    (drilled ?p - part)
    (fixture ?s - spot))

  (:action pick
    :parameters (?a - arm ?t - thing ?s - spot)
    :precondition (and (idle ?a) (on ?t ?s))
    :effect (and (grasping ?a ?t) (not (on ?t ?s)) (not (idle ?a))))

  (:action place
    :parameters (?a - arm ?t - thing ?s - spot)
    :precondition (grasping ?a ?t)
    :effect (and (on ?t ?s) (idle ?a) (not (grasping ?a ?t))))

  (:action open-drawer
    :parameters (?a - arm ?d - drawer)
    :precondition (and (idle ?a) (not (drawer-open ?d)))
    :effect (drawer-open ?d))

  (:action close-drawer
    :parameters (?a - arm ?d - drawer)
    :precondition (and (idle ?a) (drawer-open ?d))
    :effect (not (drawer-open ?d)))

  (:action take-out
    :parameters (?a - arm ?t - thing ?d - drawer)
    :precondition (and (idle ?a) (drawer-open ?d) (in-drawer ?t ?d))
    :effect (and (grasping ?a ?t) (not (in-drawer ?t ?d)) (not (idle ?a))))

  (:action stow
    :parameters (?a - arm ?t - thing ?d - drawer)
    :precondition (and (drawer-open ?d) (grasping ?a ?t))
    :effect (and (in-drawer ?t ?d) (idle ?a) (not (grasping ?a ?t))))

  (:action turn-handle
    :parameters (?a - arm ?v - valve)
    :precondition (and (idle ?a) (not (handle-turned ?v)))
    :effect (handle-turned ?v))

  (:action turn-handle-back
    :parameters (?a - arm ?v - valve)
    :precondition (and (idle ?a) (handle-turned ?v))
    :effect (not (handle-turned ?v)))

  (:action oil
    :parameters (?a - arm ?t - tool)
    :precondition (and (grasping ?a ?t) (bit ?t))
    :effect (oiled ?t))

  (:action drill
    :parameters (?a - arm ?t - tool ?p - part ?s - spot ?v - valve)
    :precondition (and (grasping ?a ?t) (bit ?t) (oiled ?t) (on ?p ?s) (fixture ?s)
                       (handle-turned ?v))
    :effect (drilled ?p)))
