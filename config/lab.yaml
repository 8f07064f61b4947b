# The default lab scene (the paper's Sec. V / Fig. 8 made concrete; see docs/conventions.md).
# Units: metres, colours BGR [b, g, r] or a name.  Landmark order = pair order
# (theta_12, theta_23, theta_31).  Read by anglenav_ros.sim.world.World.from_yaml.
world:
  room: {x_min: 0.0, x_max: 12.0, y_min: 0.0, y_max: 8.0, height: 3.0,
         wall_colour: [185, 195, 200], floor_colour: [95, 110, 125],
         ceiling_colour: [225, 225, 225], texture_seed: 7}
  camera_height: 1.0          # panoramic camera above the floor
  robot_radius: 0.26          # B21R footprint, for collision checks
  landmarks:
    - {id: L1, colour: red,   x: 4.5, y: 5.0, radius: 0.15, height: 1.5}
    - {id: L2, colour: green, x: 7.5, y: 5.0, radius: 0.15, height: 1.5}
    - {id: L3, colour: blue,  x: 6.0, y: 3.0, radius: 0.15, height: 1.5}
  # Marked goals: A in the triangle, F in the circle but not the triangle,
  # C and D in H, B and E elsewhere (circumcircle centre (6.0, 4.5625), r 1.5625).
  goals:
    A: [6.0, 4.3]
    B: [10.0, 2.0]
    C: [6.0, 1.2]
    D: [2.5, 6.5]
    E: [2.0, 2.0]
    F: [6.0, 5.8]
  distractors: []
  occluders: []
