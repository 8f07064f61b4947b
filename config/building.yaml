# A building for teach-and-repeat routes (docs/routes.md): three rooms in a row,
# 14 m x 9 m each, joined by 1.4 m doorways in the interior walls.  Eleven landmarks,
# each its own colour (the tracker tells them apart by colour alone; see
# config/tracker_building.yaml and docs/routes.md), three or four per room: from inside
# a room the walls hide every other room's landmarks but the few seen through a doorway.
# Units: metres, colours BGR [b, g, r] or a name.  Read by
# anglenav_ros.sim.world.World.from_yaml.
world:
  room: {x_min: 0.0, x_max: 42.0, y_min: 0.0, y_max: 9.0, height: 3.0,
         wall_colour: [185, 195, 200], floor_colour: [95, 110, 125],
         ceiling_colour: [225, 225, 225], texture_seed: 11}
  camera_height: 1.0
  robot_radius: 0.26
  # Interior walls: floor-to-ceiling segments; the gaps between them are doorways.
  walls:
    - {from: [14.0, 0.0], to: [14.0, 3.8], thickness: 0.1}   # room A | room B
    - {from: [14.0, 5.2], to: [14.0, 9.0], thickness: 0.1}
    - {from: [28.0, 0.0], to: [28.0, 2.8], thickness: 0.1}   # room B | room C
    - {from: [28.0, 4.2], to: [28.0, 9.0], thickness: 0.1}
  landmarks:
    # room A: four at the corners of the stretch the path crosses, so the path is inside
    # a triangle of them (the basic law is certain there, rule 1)
    - {id: L1, colour: [25, 11, 217],   x: 1.5,  y: 7.5, radius: 0.15, height: 1.5}
    - {id: L2, colour: [11, 217, 145],  x: 12.5, y: 7.5, radius: 0.15, height: 1.5}
    - {id: L3, colour: [217, 11, 11],   x: 1.5,  y: 1.5, radius: 0.15, height: 1.5}
    - {id: L4, colour: [148, 217, 11],  x: 12.5, y: 1.5, radius: 0.15, height: 1.5}
    # room B
    - {id: L5, colour: [11, 148, 217],  x: 15.5, y: 1.5, radius: 0.15, height: 1.5}
    - {id: L6, colour: [28, 217, 11],   x: 16.0, y: 7.5, radius: 0.15, height: 1.5}
    - {id: L7, colour: [217, 11, 107],  x: 26.5, y: 7.5, radius: 0.15, height: 1.5}
    - {id: L8, colour: [217, 100, 11],  x: 26.2, y: 1.5, radius: 0.15, height: 1.5}
    # room C
    - {id: L9, colour: [11, 55, 217],   x: 29.5, y: 7.0, radius: 0.15, height: 1.5}
    - {id: L10, colour: [11, 217, 55],  x: 29.8, y: 1.5, radius: 0.15, height: 1.5}
    - {id: L11, colour: [141, 11, 217], x: 37.0, y: 4.5, radius: 0.15, height: 1.5}
  # The path the route experiment teaches by driving it (30.8 m): from inside room A's
  # landmark triangle, through both doorways, to inside room C's.
  teach_path:
    - [4.5, 4.0]
    - [8.0, 3.5]
    - [12.0, 4.5]
    - [14.0, 4.5]
    - [16.5, 4.5]
    - [20.5, 4.0]
    - [25.5, 3.5]
    - [28.0, 3.5]
    - [31.0, 3.5]
    - [35.0, 4.3]
  goals:
    start: [4.5, 4.0]
    end: [35.0, 4.3]
  distractors: []
  occluders: []
