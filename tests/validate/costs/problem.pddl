; Roads a-b (5), b-c (2), a-c (9); the road c-a exists but has no length.
(define (problem deliver)
  (:domain delivery-costs)
  (:objects a b c - place t1 - truck)
  (:init
    (at t1 a)
    (road a b) (road b c) (road a c) (road c a)
    (= (road-length a b) 5)
    (= (road-length b c) 2)
    (= (road-length a c) 9)
    (= (total-cost) 0))
  (:goal (and (at t1 c) (loaded t1)))
  (:metric minimize (total-cost)))
