; A utility wing: a droid moves between rooms to do the chores. The garage has an alarm and a
; car charger with an arm that swings out to charge the car; the laundry has a washer whose
; handle is turned to open it and an iron that is warm while switched on; the robot vacuum
; lives in its dock and cleans a room once undocked.
;
; Optimal plans leave the garage alarm disarmed, the charging arm out, the washer's handle
; turned, the iron warm, the robot vacuum off its dock and the laundry basket where it was last
; used: the omissions a person would notice. A car charged, a room vacuumed and a shirt ironed
; or washed cannot be undone and are never omissions.
(define (domain utility)
  (:requirements :strips :typing :negative-preconditions)
  (:types
    droid room stuff alarm charger washer iron vacuum car - object
    basket - stuff)
  (:predicates
    (droid-in ?d - droid ?r - room)
    (adjoins ?r - room ?s - room)
    (toting ?d - droid ?x - stuff)
    (unburdened ?d - droid)
    (kept ?x - stuff ?r - room)
    (in-washer ?x - stuff ?w - washer)
    (alarm-armed ?a - alarm)
    (alarm-in ?a - alarm ?r - room)
    (protected ?r - room)
    (charger-in ?c - charger ?r - room)
    (charging-arm-out ?c - charger)
    (car-charged ?k - car)
    (parked ?k - car ?r - room)
    (washer-in ?w - washer ?r - room)
    (handle-turned ?w - washer)
    (washed ?x - stuff)
    (iron-in ?i - iron ?r - room)
    (warm ?i - iron)
    (ironed ?x - stuff)
    (robot-vacuum-docked ?v - vacuum)
    (dock-in ?v - vacuum ?r - room)
    (vacuumed ?r - room)
    (clothing ?x - stuff))

  ; A protected room is entered only with its alarm disarmed.
  (:action go
    :parameters (?d - droid ?from - room ?to - room)
    :precondition (and (droid-in ?d ?from) (adjoins ?from ?to) (not (protected ?to)))
    :effect (and (droid-in ?d ?to) (not (droid-in ?d ?from))))

  (:action go-protected
    :parameters (?d - droid ?a - alarm ?from - room ?to - room)
    :precondition (and (droid-in ?d ?from) (adjoins ?from ?to) (protected ?to) (alarm-in ?a ?to)
                       (not (alarm-armed ?a)))
    :effect (and (droid-in ?d ?to) (not (droid-in ?d ?from))))

  ; The keypad is by the door, reachable from either side.
  (:action disarm
    :parameters (?d - droid ?a - alarm ?r - room ?s - room)
    :precondition (and (droid-in ?d ?r) (alarm-in ?a ?s) (adjoins ?r ?s) (alarm-armed ?a))
    :effect (not (alarm-armed ?a)))

  (:action arm-alarm
    :parameters (?d - droid ?a - alarm ?r - room ?s - room)
    :precondition (and (droid-in ?d ?r) (alarm-in ?a ?s) (adjoins ?r ?s) (not (alarm-armed ?a)))
    :effect (alarm-armed ?a))

  (:action swing-out-charging-arm
    :parameters (?d - droid ?c - charger ?r - room)
    :precondition (and (droid-in ?d ?r) (charger-in ?c ?r) (not (charging-arm-out ?c)))
    :effect (charging-arm-out ?c))

  (:action stow-charging-arm
    :parameters (?d - droid ?c - charger ?r - room)
    :precondition (and (droid-in ?d ?r) (charger-in ?c ?r) (charging-arm-out ?c))
    :effect (not (charging-arm-out ?c)))

  (:action charge-car
    :parameters (?d - droid ?c - charger ?k - car ?r - room)
    :precondition (and (droid-in ?d ?r) (charger-in ?c ?r) (parked ?k ?r) (charging-arm-out ?c))
    :effect (car-charged ?k))

  (:action turn-handle
    :parameters (?d - droid ?w - washer ?r - room)
    :precondition (and (droid-in ?d ?r) (washer-in ?w ?r) (not (handle-turned ?w)))
    :effect (handle-turned ?w))

  (:action turn-handle-back
    :parameters (?d - droid ?w - washer ?r - room)
    :precondition (and (droid-in ?d ?r) (washer-in ?w ?r) (handle-turned ?w))
    :effect (not (handle-turned ?w)))

  (:action load-washer
    :parameters (?d - droid ?x - stuff ?w - washer ?r - room)
    :precondition (and (droid-in ?d ?r) (washer-in ?w ?r) (handle-turned ?w) (toting ?d ?x))
    :effect (and (in-washer ?x ?w) (unburdened ?d) (not (toting ?d ?x))))

  (:action unload-washer
    :parameters (?d - droid ?x - stuff ?w - washer ?r - room)
    :precondition (and (droid-in ?d ?r) (washer-in ?w ?r) (handle-turned ?w) (in-washer ?x ?w)
                       (unburdened ?d))
    :effect (and (toting ?d ?x) (not (in-washer ?x ?w)) (not (unburdened ?d))))

  ; The washer runs only with its handle back.
  (:action wash
    :parameters (?d - droid ?x - stuff ?w - washer ?r - room)
    :precondition (and (droid-in ?d ?r) (washer-in ?w ?r) (in-washer ?x ?w)
                       (not (handle-turned ?w)))
    :effect (washed ?x))

  (:action switch-iron-on
    :parameters (?d - droid ?i - iron ?r - room)
    :precondition (and (droid-in ?d ?r) (iron-in ?i ?r) (not (warm ?i)))
    :effect (warm ?i))

  (:action switch-iron-off
    :parameters (?d - droid ?i - iron ?r - room)
    :precondition (and (droid-in ?d ?r) (iron-in ?i ?r) (warm ?i))
    :effect (not (warm ?i)))

  ; Ironing needs the shirt laid in the basket in the laundry.
  (:action press
    :parameters (?d - droid ?x - stuff ?b - basket ?i - iron ?r - room)
    :precondition (and (droid-in ?d ?r) (iron-in ?i ?r) (warm ?i) (toting ?d ?x) (clothing ?x)
                       (kept ?b ?r))
    :effect (ironed ?x))

  (:action undock-vacuum
    :parameters (?d - droid ?v - vacuum ?r - room)
    :precondition (and (droid-in ?d ?r) (dock-in ?v ?r) (robot-vacuum-docked ?v))
    :effect (not (robot-vacuum-docked ?v)))

  (:action dock-vacuum
    :parameters (?d - droid ?v - vacuum ?r - room)
    :precondition (and (droid-in ?d ?r) (dock-in ?v ?r) (not (robot-vacuum-docked ?v)))
    :effect (robot-vacuum-docked ?v))

  (:action send-vacuum
    :parameters (?d - droid ?v - vacuum ?r - room)
    :precondition (and (not (robot-vacuum-docked ?v)) (droid-in ?d ?r))
    :effect (vacuumed ?r))

  (:action pick
    :parameters (?d - droid ?x - stuff ?r - room)
    :precondition (and (droid-in ?d ?r) (kept ?x ?r) (unburdened ?d))
    :effect (and (toting ?d ?x) (not (kept ?x ?r)) (not (unburdened ?d))))

  (:action put
    :parameters (?d - droid ?x - stuff ?r - room)
    :precondition (and (droid-in ?d ?r) (toting ?d ?x))
    :effect (and (kept ?x ?r) (unburdened ?d) (not (toting ?d ?x)))))
