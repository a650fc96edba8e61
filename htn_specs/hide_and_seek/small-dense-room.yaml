strategies:
  - name: behind-bookshelf
    waypoints: [c02_05]
    hide_at: c00_07
  - name: east-nook
    waypoints: []
    hide_at: east-nook
  - name: behind-piano
    waypoints: [c04_07]
    hide_at: c06_07
  - name: behind-cabinet
    waypoints: [c07_03]
    hide_at: c07_07
  - name: west-nook
    waypoints: []
    hide_at: west-nook
  - name: behind-table
    waypoints: []
    hide_at: c05_00
  - name: behind-sofa
    waypoints: []
    hide_at: c02_02
