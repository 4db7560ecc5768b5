; The seed's ablation (section 4.2, takeaway (i)): the closed fridge as a soft goal. Leaving it
; open costs 10 in the metric, more than the one extra step of closing it, so an optimal planner
; now returns the 8-step plan with close-fridge.
(define (problem beer-from-fridge-soft)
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
  (:goal (and (bottle-open beer-bottle) (item-at beer-bottle table)
              (preference fridge-closed (fridge-closed))))
  (:metric minimize (* 10 (is-violated fridge-closed))))
