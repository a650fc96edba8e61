strategies:
  - name: behind-sofa
    waypoints: [c04_04]
    hide_at: c02_02
  - name: behind-west-plant
    waypoints: [c07_02]
    hide_at: c05_00
  - name: partition-nook
    waypoints: [c04_09]
    hide_at: partition-nook
  - name: south-west-nook
    waypoints: [c11_03]
    hide_at: south-west-nook
  - name: behind-fridge
    waypoints: [c12_11]
    hide_at: behind-fridge
  - name: behind-cabinet
    waypoints: [c10_06]
    hide_at: c12_08
  - name: behind-east-plant
    waypoints: [c08_11]
    hide_at: c11_12
  - name: behind-pillar
    waypoints: [c05_06]
    hide_at: behind-pillar
