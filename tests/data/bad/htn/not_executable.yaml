goals:
  - name: Backwards
    htn:
      chain:
        - "(pour yogurt glass)"
        - "(gather yogurt)"
        - "(gather glass)"
