; Both cubes start on platform-a with their red side up. The black dot is on cube-a's yellow
; side (the robot does not know which cube has it: there are no has-black-dot facts). The four
; side symbols form a ring about the x axis: red -> green -> blue -> yellow -> red.
(define (problem cube-black-dot-2)
  (:domain cube-black-dot)
  (:objects
    cube-a cube-b - cube
    side-red side-blue side-yellow - side
    x - axis)
  (:init
    (on-platform cube-a platform-a)
    (on-platform cube-b platform-a)
    (cube-side-up cube-a side-red)
    (cube-side-up cube-b side-red)
    (dot-on cube-a side-yellow)
    (quarter-turn x side-red side-green)
    (quarter-turn x side-green side-blue)
    (quarter-turn x side-blue side-yellow)
    (quarter-turn x side-yellow side-red)
    (quarter-turn x side-green side-red)
    (quarter-turn x side-blue side-green)
    (quarter-turn x side-yellow side-blue)
    (quarter-turn x side-red side-yellow))
  (:goal (correct-cube-on-platform cube-a platform-b)))
