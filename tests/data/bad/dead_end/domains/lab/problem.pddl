(define (problem bench)
  (:domain lab)
  (:objects
    human robot - agent
    buffer polymerase primer dntp ethanol salt - reagent
    glycerol tris edta mgcl2 kcl bsa dmso betaine formamide nacl sds triton tween dtt atp gtp ctp utp hepes urea guanidine imidazole glucose sucrose agarose - reagent
    tube - tube)
  (:init
    (on-shelf buffer) (on-shelf polymerase) (on-shelf primer) (on-shelf dntp)
    (in-cabinet ethanol) (on-shelf salt)
    (on-shelf glycerol) (on-shelf tris) (on-shelf edta) (on-shelf mgcl2) (on-shelf kcl) (on-shelf bsa) (on-shelf dmso) (on-shelf betaine) (on-shelf formamide) (on-shelf nacl) (on-shelf sds) (on-shelf triton) (on-shelf tween) (on-shelf dtt) (on-shelf atp) (on-shelf gtp) (on-shelf ctp) (on-shelf utp) (on-shelf hepes) (on-shelf urea) (on-shelf guanidine) (on-shelf imidazole) (on-shelf glucose) (on-shelf sucrose) (on-shelf agarose))
  (:goal (and (contains tube buffer))))
