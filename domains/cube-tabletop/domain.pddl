; The cube with a hidden black dot on a real tabletop: the same actions and names as
; `cube-black-dot`, with the delete effects physics implies, so that every plan is one the
; simulated Franka Panda can carry out and its perception can confirm: picking a cube up takes it
; off its platform and needs an empty hand, placing it releases it, a quarter turn replaces the
; side that was up. (The seed's add-only variant lets a planner inspect a cube on platform-a
; while holding it; the simulator's step checks flag such plans.) This is the domain
; `cogent sim` executes by default.
(define (domain cube-tabletop)
  (:requirements :strips :typing :negative-preconditions)
  (:types
    cube platform side axis - object)
  (:constants
    platform-a platform-b - platform
    side-green - side)
  (:predicates
    (on-platform ?c - cube ?p - platform)
    (holding ?c - cube)
    (hand-empty)
    (cube-side-up ?c - cube ?s - side)
    (inspected ?c - cube ?p - platform)
    (has-black-dot ?c - cube ?s - side)
    (is-correct-cube ?c - cube)
    (correct-cube-on-platform ?c - cube ?p - platform)
    ; static: where the dot really is (what the camera can find)
    (dot-on ?c - cube ?s - side)
    ; static: a quarter turn about ?ax brings ?to up where ?from was up
    (quarter-turn ?ax - axis ?from ?to - side))

  (:action pick-up
    :parameters (?c - cube ?p - platform)
    :precondition (and (on-platform ?c ?p) (hand-empty))
    :effect (and (holding ?c) (not (on-platform ?c ?p)) (not (hand-empty))))

  (:action place
    :parameters (?c - cube ?p - platform)
    :precondition (holding ?c)
    :effect (and (on-platform ?c ?p) (not (holding ?c)) (hand-empty)))

  (:action rotate-cube
    :parameters (?c - cube ?ax - axis ?from ?to - side)
    :precondition (and (holding ?c) (cube-side-up ?c ?from) (quarter-turn ?ax ?from ?to))
    :effect (and (cube-side-up ?c ?to) (not (cube-side-up ?c ?from))))

  (:action inspect-cube-on-platform-a
    :parameters (?c - cube)
    :precondition (on-platform ?c platform-a)
    :effect (inspected ?c platform-a))

  (:action discover-black-dot
    :parameters (?c - cube ?s - side)
    :precondition (and (inspected ?c platform-a) (dot-on ?c ?s))
    :effect (has-black-dot ?c ?s))

  (:action identify-correct-cube
    :parameters (?c - cube ?s - side)
    :precondition (has-black-dot ?c ?s)
    :effect (is-correct-cube ?c))

  (:action mark-correctly-placed
    :parameters (?c - cube)
    :precondition (and (is-correct-cube ?c) (on-platform ?c platform-b) (cube-side-up ?c side-green))
    :effect (correct-cube-on-platform ?c platform-b)))
