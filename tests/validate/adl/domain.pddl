; Fixture: full ADL semantics. The bag carries whatever is in it (forall + when); the vault
; opens only with a key in the bag (or + exists); tidying a place needs every document there
; out of the bag (forall + imply); moving needs two different places (equality). flip-lamp's
; conditional effects are both judged in the state before the step (a toggle); revisit deletes
; and adds the same atom (adds win).
(define (domain adl-briefcase)
  (:requirements :adl :typing :equality)
  (:types
    place portable container - object
    key document - portable)
  (:constants bag - container home - place)
  (:predicates
    (at ?x - (either portable container) ?p - place)
    (in ?x - portable)
    (locked ?p - place)
    (tidy ?p - place)
    (visited ?p - place)
    (lamp-on))
  (:action move
    :parameters (?from ?to - place)
    :precondition (and (at bag ?from) (not (= ?from ?to))
                       (or (not (locked ?to)) (exists (?k - key) (in ?k))))
    :effect (and (at bag ?to) (not (at bag ?from)) (visited ?to)
                 (forall (?x - portable)
                   (when (in ?x) (and (at ?x ?to) (not (at ?x ?from)))))))
  (:action put-in
    :parameters (?x - portable ?p - place)
    :precondition (and (at ?x ?p) (at bag ?p) (not (in ?x)))
    :effect (in ?x))
  (:action take-out
    :parameters (?x - portable)
    :precondition (in ?x)
    :effect (not (in ?x)))
  (:action tidy-up
    :parameters (?p - place)
    :precondition (and (at bag ?p)
                       (forall (?x - document) (imply (at ?x ?p) (not (in ?x)))))
    :effect (tidy ?p))
  (:action flip-lamp
    :parameters ()
    :precondition (and)
    :effect (and (when (lamp-on) (not (lamp-on))) (when (not (lamp-on)) (lamp-on))))
  (:action revisit
    :parameters (?p - place)
    :precondition (at bag ?p)
    :effect (and (not (visited ?p)) (visited ?p))))
