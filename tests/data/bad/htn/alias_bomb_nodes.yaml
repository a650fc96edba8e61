# A "billion laughs" made of aliased HTN nodes: each level is a clique of ten
# copies of the level below (the loader would build 10^8 nodes).
goals:
  - name: Laughs
    abstract: true
    htn:
      chain:
        - &n0 {chain: ["(gather oats)"]}
        - &n1 {clique: [*n0, *n0, *n0, *n0, *n0, *n0, *n0, *n0, *n0, *n0]}
        - &n2 {clique: [*n1, *n1, *n1, *n1, *n1, *n1, *n1, *n1, *n1, *n1]}
        - &n3 {clique: [*n2, *n2, *n2, *n2, *n2, *n2, *n2, *n2, *n2, *n2]}
        - &n4 {clique: [*n3, *n3, *n3, *n3, *n3, *n3, *n3, *n3, *n3, *n3]}
        - &n5 {clique: [*n4, *n4, *n4, *n4, *n4, *n4, *n4, *n4, *n4, *n4]}
        - &n6 {clique: [*n5, *n5, *n5, *n5, *n5, *n5, *n5, *n5, *n5, *n5]}
        - &n7 {clique: [*n6, *n6, *n6, *n6, *n6, *n6, *n6, *n6, *n6, *n6]}
        - {clique: [*n7, *n7, *n7, *n7, *n7, *n7, *n7, *n7, *n7, *n7]}
