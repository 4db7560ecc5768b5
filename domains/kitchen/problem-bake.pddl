; Bake the bread and bring it to the table: the optimal plan leaves the oven open and on.
(define (problem kitchen-bake)
  (:domain kitchen)
  (:objects
    robot1 - robot
    counter sink stove dining-table - location
    fridge1 - fridge
    cupboard1 - cupboard
    microwave1 - microwave
    oven1 - oven
    kitchen-tap - tap
    soup bread - food
    glass1 - cup)
  (:init
    (at robot1 dining-table)
    (hand-empty robot1)
    (container-at fridge1 counter)
    (container-at microwave1 counter)
    (container-at cupboard1 sink)
    (container-at oven1 stove)
    (tap-at kitchen-tap sink)
    (closed fridge1) (closed cupboard1) (closed microwave1) (closed oven1)
    (tap-closed kitchen-tap)
    (switched-off oven1)
    (in soup fridge1)
    (at_item bread counter)
    (in glass1 cupboard1))
  (:goal (and (baked bread) (at_item bread dining-table))))
