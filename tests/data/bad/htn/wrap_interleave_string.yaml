goals:
  - name: Oats
    htn: {chain: ["(gather oats)"]}
  - name: Salty Oats
    extends: Oats
    wrap:
      - {kind: clique, nodes: ["(gather salt)"], interleave: "no"}
