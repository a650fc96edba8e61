goals:
  - name: Double
    htn:
      clique:
        - "(gather yogurt)"
        - chain: ["(gather oats)", "(gather yogurt)"]
