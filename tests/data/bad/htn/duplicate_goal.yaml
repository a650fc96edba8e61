goals:
  - name: Oats
    htn: {chain: ["(gather oats)"]}
  - name: Oats
    htn: {chain: ["(gather salt)"]}
