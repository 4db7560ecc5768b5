; The cube with a hidden black dot (seed paper, appendix A), exploration variant.
;
; Two cubes sit on platform-a. One of them carries a black dot on one of its sides; the robot
; must find it (inspect the cube on platform-a, discover the dot, identify the cube as the
; correct one), then pick it up, turn it so that its green side is up, place it on platform-b
; and mark it as correctly placed.
;
; As in the seed, every effect only ADDS facts (monotone, add-only dynamics): picking a cube up
; does not take it off its platform in the model, and a rotation adds a side-up fact without
; removing the old one. Nothing forces the inspect -> discover -> identify pipeline early, and
; the sides make the space symmetric: blind search has to wade through many interleavings.
;
; Physically: pick-up and place are grasps and releases of the Franka Panda's gripper;
; rotate-cube is a quarter turn of the held cube about one axis (x, y or z) that brings side
; ?to up where ?from was up; inspect-cube-on-platform-a is a look with the camera.
(define (domain cube-black-dot)
  (:requirements :strips :typing)
  (:types
    cube platform side axis - object)
  (:constants
    platform-a platform-b - platform
    side-green - side)
  (:predicates
    (on-platform ?c - cube ?p - platform)
    (holding ?c - cube)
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
    :precondition (on-platform ?c ?p)
    :effect (holding ?c))

  (:action place
    :parameters (?c - cube ?p - platform)
    :precondition (holding ?c)
    :effect (on-platform ?c ?p))

  (:action rotate-cube
    :parameters (?c - cube ?ax - axis ?from ?to - side)
    :precondition (and (holding ?c) (cube-side-up ?c ?from) (quarter-turn ?ax ?from ?to))
    :effect (cube-side-up ?c ?to))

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
