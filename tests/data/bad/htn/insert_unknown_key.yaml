goals:
  - name: Oats
    htn: {id: root, chain: ["(gather oats)", "(gather salt)"]}
  - name: Sweet Oats
    extends: Oats
    insert:
      - into: root
        nodse: ["(gather sugar)"]
