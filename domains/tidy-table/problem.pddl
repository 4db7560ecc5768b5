; The cup and the plate are on the dining table; put both on the kitchen shelf.
(define (problem tidy-the-table)
  (:domain tidy-table)
  (:objects
    robot1 - robot
    dining-table kitchen-shelf - location
    cup plate - item)
  (:init
    (at robot1 dining-table)
    (hand-empty robot1)
    (at_item cup dining-table)
    (at_item plate dining-table))
  (:goal (and (at_item cup kitchen-shelf) (at_item plate kitchen-shelf))))
