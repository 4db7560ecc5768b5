(define (domain kitchen)
  (:predicates (at ?r ?l)))
  )
