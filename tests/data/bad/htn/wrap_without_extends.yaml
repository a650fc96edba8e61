goals:
  - name: Oats
    htn: {chain: ["(gather oats)"]}
    wrap:
      - {kind: clique, nodes: ["(gather salt)"]}
