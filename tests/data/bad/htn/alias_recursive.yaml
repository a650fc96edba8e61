# An alias inside the node it names: infinitely deep once expanded.
goals:
  - name: Forever
    htn: &loop {chain: ["(gather oats)", *loop]}
