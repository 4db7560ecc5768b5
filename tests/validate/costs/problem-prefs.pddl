; Soft goals: loaded (weight 10) and ending at b (weight 4); the metric counts the cost twice
; and adds 1.
(define (problem deliver-prefs)
  (:domain delivery-costs)
  (:objects a b c - place t1 - truck)
  (:init
    (at t1 a)
    (road a b) (road b c) (road a c) (road c a)
    (= (road-length a b) 5)
    (= (road-length b c) 2)
    (= (road-length a c) 9)
    (= (total-cost) 0))
  (:goal (and (at t1 c)
              (preference loaded-first (loaded t1))
              (preference end-at-b (at t1 b))))
  (:metric minimize (+ (* 2 (total-cost)) (* 10 (is-violated loaded-first)) (* 4 (is-violated end-at-b)) 1)))
