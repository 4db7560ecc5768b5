(define (domain kitchen)
  (:requirements :strips :durative-actions)
  (:predicates (at ?r ?l)))
