(define (problem kitchen-1)
  (:domain kitchen)
  (:init)
  (:goal (and)))
