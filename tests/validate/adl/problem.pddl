; Bring doc1 to the vault (locked: a key must be in the bag) and tidy the vault; doc2 stays
; in the office. No document may be left in the bag at home.
(define (problem vault-run)
  (:domain adl-briefcase)
  (:objects office vault - place key1 - key doc1 doc2 - document)
  (:init
    (at bag home) (at key1 home) (at doc1 home) (at doc2 office)
    (locked vault))
  (:goal (and (at doc1 vault) (tidy vault)
              (forall (?d - document) (imply (at ?d home) (not (in ?d))))
              (exists (?p - place) (and (visited ?p) (not (= ?p home)))))))
