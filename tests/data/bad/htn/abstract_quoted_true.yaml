goals:
  - name: Oats Base
    abstract: "true"
    htn: {chain: ["(gather oats)"]}
