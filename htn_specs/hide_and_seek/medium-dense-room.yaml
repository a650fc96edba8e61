strategies:
  - name: behind-wardrobe
    waypoints: [c04_02]
    hide_at: c01_01
  - name: behind-sofa
    waypoints: []
    hide_at: c03_01
  - name: partition-nook
    waypoints: [c04_07]
    hide_at: partition-nook
  - name: behind-bookshelf
    waypoints: [c04_08]
    hide_at: c00_08
  - name: south-west-nook
    waypoints: [c08_02]
    hide_at: south-west-nook
  - name: behind-fridge
    waypoints: [c08_08]
    hide_at: behind-fridge
  - name: behind-plant
    waypoints: [c05_09]
    hide_at: c07_10
  - name: behind-cabinet
    waypoints: [c06_06]
    hide_at: c08_07
