; A garden kept by a valet. The valet walks between spots; the shed has a door; tools hang on
; hooks in the shed; the garden tap feeds the hose. Plants are watered at the tap's spot or with
; the watering can; hedges are trimmed with the shears.
;
; Optimal plans leave the shed door open, the tap running and the shears or the can wherever
; they were last used: the omissions a person would notice. Watering and trimming cannot be
; undone and are never omissions; where the valet stands and what it bears are its own state.
(define (domain garden)
  (:requirements :strips :typing :negative-preconditions)
  (:types
    valet spot gear hook plant hedge - object)
  (:predicates
    (stands ?v - valet ?s - spot)
    (path ?s - spot ?t - spot)
    (bears ?v - valet ?g - gear)
    (unladen ?v - valet)
    (lying ?g - gear ?s - spot)
    (hangs ?g - gear ?h - hook)
    (hook-at ?h - hook ?s - spot)
    (indoors ?s - spot)
    (shed-door-open)
    (tap-running)
    (tap-spot ?s - spot)
    (can ?g - gear)
    (shears ?g - gear)
    (can-full ?g - gear)
    (grows ?p - plant ?s - spot)
    (hedge-at ?h - hedge ?s - spot)
    (watered ?p - plant)
    (trimmed ?h - hedge))

  ; The shed is indoors: the valet goes in or out only through its open door.
  (:action walk
    :parameters (?v - valet ?from - spot ?to - spot)
    :precondition (and (stands ?v ?from) (path ?from ?to) (not (indoors ?from)) (not (indoors ?to)))
    :effect (and (stands ?v ?to) (not (stands ?v ?from))))

  (:action walk-through-door
    :parameters (?v - valet ?from - spot ?to - spot)
    :precondition (and (stands ?v ?from) (path ?from ?to) (shed-door-open))
    :effect (and (stands ?v ?to) (not (stands ?v ?from))))

  (:action open-shed
    :parameters (?v - valet ?s - spot)
    :precondition (and (stands ?v ?s) (not (shed-door-open)))
    :effect (shed-door-open))

  (:action close-shed
    :parameters (?v - valet ?s - spot)
    :precondition (and (stands ?v ?s) (shed-door-open))
    :effect (not (shed-door-open)))

  (:action unhook
    :parameters (?v - valet ?g - gear ?h - hook ?s - spot)
    :precondition (and (stands ?v ?s) (hook-at ?h ?s) (hangs ?g ?h) (unladen ?v))
    :effect (and (bears ?v ?g) (not (hangs ?g ?h)) (not (unladen ?v))))

  (:action hang-up
    :parameters (?v - valet ?g - gear ?h - hook ?s - spot)
    :precondition (and (stands ?v ?s) (hook-at ?h ?s) (bears ?v ?g))
    :effect (and (hangs ?g ?h) (unladen ?v) (not (bears ?v ?g))))

  (:action lift
    :parameters (?v - valet ?g - gear ?s - spot)
    :precondition (and (stands ?v ?s) (lying ?g ?s) (unladen ?v))
    :effect (and (bears ?v ?g) (not (lying ?g ?s)) (not (unladen ?v))))

  (:action lay-down
    :parameters (?v - valet ?g - gear ?s - spot)
    :precondition (and (stands ?v ?s) (bears ?v ?g))
    :effect (and (lying ?g ?s) (unladen ?v) (not (bears ?v ?g))))

  (:action turn-tap-on
    :parameters (?v - valet ?s - spot)
    :precondition (and (stands ?v ?s) (tap-spot ?s) (not (tap-running)))
    :effect (tap-running))

  (:action turn-tap-off
    :parameters (?v - valet ?s - spot)
    :precondition (and (stands ?v ?s) (tap-spot ?s) (tap-running))
    :effect (not (tap-running)))

  (:action fill-can
    :parameters (?v - valet ?g - gear ?s - spot)
    :precondition (and (stands ?v ?s) (tap-spot ?s) (tap-running) (bears ?v ?g) (can ?g))
    :effect (can-full ?g))

  (:action water
    :parameters (?v - valet ?g - gear ?p - plant ?s - spot)
    :precondition (and (stands ?v ?s) (grows ?p ?s) (bears ?v ?g) (can-full ?g))
    :effect (watered ?p))

  (:action trim
    :parameters (?v - valet ?g - gear ?h - hedge ?s - spot)
    :precondition (and (stands ?v ?s) (hedge-at ?h ?s) (bears ?v ?g) (shears ?g))
    :effect (trimmed ?h)))
