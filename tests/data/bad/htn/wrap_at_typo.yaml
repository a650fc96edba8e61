goals:
  - name: Oats
    htn: {chain: ["(gather oats)"]}
  - name: Salty Oats
    extends: Oats
    wrap:
      - {kind: chain, nodes: ["(gather salt)"], at: strat}
