; Open a beer from the fridge and place it on the table. The fridge starts closed; the bottle
; opener lies on the table.
(define (problem beer-from-fridge)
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
  (:goal (and (bottle-open beer-bottle) (item-at beer-bottle table))))
