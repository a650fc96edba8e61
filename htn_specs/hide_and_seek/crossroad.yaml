strategies:
  - name: behind-bookshelf
    waypoints: [c03_07]
    hide_at: c01_03
  - name: behind-statue
    waypoints: [c03_07]
    hide_at: c00_11
  - name: north-east-alcove
    waypoints: [c07_11]
    hide_at: north-east-alcove
  - name: south-east-alcove
    waypoints: [c07_11]
    hide_at: south-east-alcove
  - name: behind-sofa
    waypoints: [c11_07]
    hide_at: c14_04
  - name: south-corner
    waypoints: [c11_07]
    hide_at: south-corner
  - name: behind-crates
    waypoints: [c07_03]
    hide_at: c04_00
  - name: behind-low-crates
    waypoints: [c07_03]
    hide_at: c10_00
