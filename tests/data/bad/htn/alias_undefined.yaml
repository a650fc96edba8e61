goals:
  - name: Oats
    htn: {chain: ["(gather oats)"]}
  - name: Salt
    htn: *salt
