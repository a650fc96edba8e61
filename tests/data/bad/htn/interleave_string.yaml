goals:
  - name: Oats
    htn:
      clique: ["(gather oats)", "(gather salt)"]
      interleave: maybe
