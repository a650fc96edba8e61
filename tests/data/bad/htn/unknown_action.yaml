goals:
  - name: Toast
    htn:
      chain:
        - "(gather oats)"
        - "(toast oats)"
