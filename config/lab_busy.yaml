# The lab scene with clutter: objects of a hue close to the landmarks' (a fire
# extinguisher, a plant pot, a recycling bin) and a person walking between the
# landmarks, occluding them now and then (the paper's Sec. V remark).
world:
  room: {x_min: 0.0, x_max: 12.0, y_min: 0.0, y_max: 8.0, height: 3.0,
         wall_colour: [185, 195, 200], floor_colour: [95, 110, 125],
         ceiling_colour: [225, 225, 225], texture_seed: 7}
  camera_height: 1.0
  robot_radius: 0.26
  landmarks:
    - {id: L1, colour: red,   x: 4.5, y: 5.0, radius: 0.15, height: 1.5}
    - {id: L2, colour: green, x: 7.5, y: 5.0, radius: 0.15, height: 1.5}
    - {id: L3, colour: blue,  x: 6.0, y: 3.0, radius: 0.15, height: 1.5}
  goals:
    A: [6.0, 4.3]
    B: [10.0, 2.0]
    C: [6.0, 1.2]
    D: [2.5, 6.5]
    E: [2.0, 2.0]
    F: [6.0, 5.8]
  distractors:
    - {id: extinguisher, colour: [45, 40, 170], x: 11.7, y: 6.5, radius: 0.08, height: 0.6}
    - {id: plant_pot, colour: [70, 140, 60], x: 0.4, y: 7.5, radius: 0.2, height: 0.5}
    - {id: recycling_bin, colour: [160, 90, 50], x: 11.6, y: 0.4, radius: 0.25, height: 0.8}
  occluders:
    - id: person
      waypoints: [[1.0, 4.0], [11.0, 4.0], [11.0, 7.0], [1.0, 7.0]]
      speed: 0.8
      radius: 0.22
      height: 1.75
      shirt: [120, 90, 60]
      trousers: [50, 40, 40]
