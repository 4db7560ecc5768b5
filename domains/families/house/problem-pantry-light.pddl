; Fetch the jar of honey from the dark pantry and put it on the kitchen table. The pantry light is
; off, so the robot switches it on to find the jar; nothing in the goal asks for it to be
; switched off again.
(define (problem pantry-light)
  (:domain house)
  (:objects
    robot1 - robot
    hall kitchen pantry - room
    kitchen-door pantry-door - door
    honey - thing)
  (:init
    (at robot1 kitchen)
    (empty-handed robot1)
    (link kitchen-door hall kitchen) (link kitchen-door kitchen hall)
    (link pantry-door kitchen pantry) (link pantry-door pantry kitchen)
    (door-open kitchen-door) (door-open pantry-door)
    (light-on kitchen) (light-on hall)
    (lies honey pantry))
  (:goal (lies honey kitchen)))
