goals:
  - name: Needs oats in pan 0
    condition: "(and (in oats pan))"
    htn:
      chain:
        - "(gather oats)"
  - name: Needs salt in pan 1
    condition: "(and (in salt pan))"
    htn:
      chain:
        - "(gather salt)"
  - name: Needs sugar in pan 2
    condition: "(and (in sugar pan))"
    htn:
      chain:
        - "(gather sugar)"
  - name: Needs nuts in pan 3
    condition: "(and (in nuts pan))"
    htn:
      chain:
        - "(gather nuts)"
  - name: Needs apple in pan 4
    condition: "(and (in apple pan))"
    htn:
      chain:
        - "(gather apple)"
  - name: Needs kale in pan 5
    condition: "(and (in kale pan))"
    htn:
      chain:
        - "(gather kale)"
  - name: Needs cheese in pan 6
    condition: "(and (in cheese pan))"
    htn:
      chain:
        - "(gather cheese)"
