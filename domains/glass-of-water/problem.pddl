; The empty glass is on the draining board by the sink; bring it full to the dining table.
(define (problem glass-of-water-to-table)
  (:domain glass-of-water)
  (:objects
    robot1 - robot
    sink dining-table - location
    glass1 - glass
    kitchen-tap - tap)
  (:init
    (at robot1 sink)
    (hand-empty robot1)
    (at_item glass1 sink)
    (tap-at kitchen-tap sink)
    (tap-closed kitchen-tap))
  (:goal (and (full glass1) (at_item glass1 dining-table))))
