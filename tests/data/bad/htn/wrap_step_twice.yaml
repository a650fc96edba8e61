goals:
  - name: Oats
    htn: {chain: ["(gather oats)", "(gather salt)"]}
  - name: More Oats
    extends: Oats
    wrap:
      - {kind: clique, nodes: ["(gather oats)"], at: start}
