goals:
  - name: Yogurt
    htn:
      chain:
        - "(gather yogurt)"
        - "(pour yogurt)"
