; Put the bin out by the gate. The front door is guarded by the house alarm, armed as the robot
; starts: it disarms the alarm at the keypad in the hall, opens the front door and carries the
; bin out. Nothing in the goal asks for the door to be closed or the alarm armed again.
(define (problem bin-out)
  (:domain house)
  (:objects
    robot1 - robot
    hall kitchen garden - room
    kitchen-door front-door - door
    house-alarm - alarm
    bin - thing)
  (:init
    (at robot1 kitchen)
    (empty-handed robot1)
    (link kitchen-door hall kitchen) (link kitchen-door kitchen hall)
    (link front-door hall garden) (link front-door garden hall)
    (door-open kitchen-door)
    (guarded front-door) (guards house-alarm front-door)
    (keypad-in house-alarm hall)
    (alarm-armed house-alarm)
    (light-on kitchen) (light-on hall) (light-on garden)
    (lies bin kitchen))
  (:goal (lies bin garden)))
