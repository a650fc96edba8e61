goals:
  - name: Oats Base
    abstract: "yes please"
    htn: {chain: ["(gather oats)"]}
