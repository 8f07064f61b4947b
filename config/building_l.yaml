# A second building for routes, written from the scene format of docs/routes.md: an
# L of three rooms (A west, B east, C north of B), 1.4 m doorways, four landmarks at
# the corners of the stretch of each room the path crosses (three in C), the eleven
# colours of config/building.yaml; tracker models in config/tracker_building_l.yaml
# (python -m anglenav_ros.sim.scene_colours).
world:
  room: {x_min: 0.0, x_max: 20.0, y_min: 0.0, y_max: 16.0, height: 3.0, texture_seed: 5}
  camera_height: 1.0
  robot_radius: 0.26
  walls:                        # centre lines, 0.1 m thick by default
    - {from: [10.0, 0.0], to: [10.0, 3.3]}
    - {from: [10.0, 4.7], to: [10.0, 16.0]}
    - {from: [10.0, 8.0], to: [14.3, 8.0]}
    - {from: [15.7, 8.0], to: [20.0, 8.0]}
  landmarks:
    - {id: A1, colour: [25, 11, 217], x: 1.0, y: 7.0}
    - {id: A2, colour: [11, 217, 145], x: 8.8, y: 7.0}
    - {id: A3, colour: [217, 11, 11], x: 1.0, y: 1.0}
    - {id: A4, colour: [148, 217, 11], x: 8.8, y: 1.0}
    - {id: B1, colour: [11, 148, 217], x: 11.2, y: 1.0}
    - {id: B2, colour: [28, 217, 11], x: 18.8, y: 1.0}
    - {id: B3, colour: [217, 11, 107], x: 18.8, y: 7.0}
    - {id: B4, colour: [217, 100, 11], x: 11.2, y: 6.8}
    - {id: C1, colour: [11, 55, 217], x: 11.2, y: 9.2}
    - {id: C2, colour: [11, 217, 55], x: 18.8, y: 9.2}
    - {id: C3, colour: [141, 11, 217], x: 15.0, y: 15.0}
  # 18.7 m from room A through B into C
  teach_path: [[4.0, 4.0], [8.5, 4.0], [11.5, 4.0], [15.0, 4.2], [15.0, 7.0], [15.0, 9.5], [15.0, 12.0]]
