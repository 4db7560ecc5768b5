(define (domain x)
  (:predicates ))
