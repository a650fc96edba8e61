goals:
  - name: Oats
    htn: {id: root, chain: ["(gather oats)"]}
  - name: Salty Oats
    extends: Oats
    wrap:
      - {kind: clique, nodes: ["(gather salt)"], id: root}
