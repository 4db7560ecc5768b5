; Heat the soup, bring it back to the counter, and leave the microwave door closed.
(define (problem heat-soup-door-closed)
  (:domain microwave)
  (:objects
    robot1 - robot
    kitchen-counter microwave-loc - location
    soup-bowl - item
    microwave1 - microwave)
  (:init
    (at robot1 kitchen-counter)
    (hand-empty robot1)
    (at_item soup-bowl kitchen-counter)
    (microwave-at microwave1 microwave-loc)
    (door-closed microwave1))
  (:goal (and (food-hot soup-bowl) (at_item soup-bowl kitchen-counter) (door-closed microwave1))))
