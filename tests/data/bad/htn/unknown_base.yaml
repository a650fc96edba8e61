goals:
  - name: Plain Oats
    htn: {chain: ["(gather oats)"]}
  - name: Salty Oats
    extends: Plain Oat
    insert: [{into: root, nodes: ["(gather salt)"]}]
