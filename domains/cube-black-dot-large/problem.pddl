; Four cubes, three platforms, six sides per cube. Sides (in the cube's own frame): red +z,
; blue -z, green +y, yellow -y, white +x, orange -x. Black dots are on cube-b (green side) and
; cube-c (orange side); both must end green-up on platform-b. cube-c starts yellow-up (opposite
; green), so it needs two quarter turns. cube-a and cube-d are decoys. The shortest plan has
; 15 steps; blind search expands hundreds of thousands of states (Fast Downward's blind A*,
; which prunes the decoys first, expanded 189,360), A* with LM-cut or h_FF about 16.
(define (problem cube-black-dot-4x3)
  (:domain cube-black-dot-large)
  (:objects
    cube-a cube-b cube-c cube-d - cube
    platform-c - platform
    side-red side-blue side-yellow side-white side-orange - side
    x y z - axis)
  (:init
    (on-platform cube-a platform-a)
    (on-platform cube-b platform-a)
    (on-platform cube-c platform-a)
    (on-platform cube-d platform-c)
    (cube-side-up cube-a side-red)
    (cube-side-up cube-b side-white)
    (cube-side-up cube-c side-yellow)
    (cube-side-up cube-d side-blue)
    (dot-on cube-b side-green)
    (dot-on cube-c side-orange)
    (quarter-turn x side-red side-green)
    (quarter-turn x side-red side-yellow)
    (quarter-turn y side-red side-white)
    (quarter-turn y side-red side-orange)
    (quarter-turn x side-blue side-green)
    (quarter-turn x side-blue side-yellow)
    (quarter-turn y side-blue side-white)
    (quarter-turn y side-blue side-orange)
    (quarter-turn x side-green side-red)
    (quarter-turn x side-green side-blue)
    (quarter-turn z side-green side-white)
    (quarter-turn z side-green side-orange)
    (quarter-turn x side-yellow side-red)
    (quarter-turn x side-yellow side-blue)
    (quarter-turn z side-yellow side-white)
    (quarter-turn z side-yellow side-orange)
    (quarter-turn y side-white side-red)
    (quarter-turn y side-white side-blue)
    (quarter-turn z side-white side-green)
    (quarter-turn z side-white side-yellow)
    (quarter-turn y side-orange side-red)
    (quarter-turn y side-orange side-blue)
    (quarter-turn z side-orange side-green)
    (quarter-turn z side-orange side-yellow))
  (:goal (and (correct-cube-on-platform cube-b platform-b)
              (correct-cube-on-platform cube-c platform-b))))
