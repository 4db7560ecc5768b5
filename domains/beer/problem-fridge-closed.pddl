; The beer task with the commonsense norm made a hard goal: the fridge must be closed at the end.
(define (problem beer-from-fridge-closed)
  (:domain beer)
  (:objects
    robot - robot
    table - location
    beer-bottle - bottle
    bottle-opener - tool)
  (:init
    (at robot table)
    (item-at bottle-opener table)
    (in-fridge beer-bottle)
    (fridge-closed))
  (:goal (and (bottle-open beer-bottle) (item-at beer-bottle table) (fridge-closed))))
