; The beer problem with an initial fact about an object it does not declare (the picker shows
; why it cannot be read).
(define (problem beer-from-fridge)
  (:domain beer)
  (:objects
    robot - robot
    table - location
    beer-bottle - bottle
    bottle-opener - tool)
  (:init
    (at robot table)
    (item-at bottle-opener counter)
    (in-fridge beer-bottle)
    (fridge-closed))
  (:goal (and (bottle-open beer-bottle) (item-at beer-bottle table))))
