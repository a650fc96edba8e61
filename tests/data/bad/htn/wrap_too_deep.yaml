# A base 100 chains deep (the most allowed) wrapped once more.
goals:
  - name: Deep
    htn: {chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: [{chain: ["(gather oats)"]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}]}
  - name: Deeper
    extends: Deep
    wrap:
      - {kind: chain, nodes: ["(gather salt)"]}
