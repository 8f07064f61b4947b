# A building for teach-and-repeat routes (docs/routes.md): three rooms in a row,
# 14 m x 9 m each, joined by 1.4 m doorways in the interior walls.  Ten landmarks,
# each its own colour (the tracker tells them apart by colour alone; see
# config/tracker_building.yaml), three or four per room: from inside a room the walls
# hide every other room's landmarks but the few seen through a doorway.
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
    # room A
    - {id: L1, colour: [11, 14, 217],  x: 2.5,  y: 7.5, radius: 0.15, height: 1.5}
    - {id: L2, colour: [11, 217, 217], x: 8.0,  y: 7.8, radius: 0.15, height: 1.5}
    - {id: L3, colour: [217, 11, 11],  x: 5.0,  y: 1.2, radius: 0.15, height: 1.5}
    # room B
    - {id: L4, colour: [11, 86, 217],  x: 17.5, y: 2.0, radius: 0.15, height: 1.5}
    - {id: L5, colour: [11, 217, 14],  x: 19.0, y: 7.5, radius: 0.15, height: 1.5}
    - {id: L6, colour: [217, 11, 117], x: 22.5, y: 5.5, radius: 0.15, height: 1.5}
    - {id: L7, colour: [217, 117, 11], x: 23.0, y: 1.5, radius: 0.15, height: 1.5}
    # room C
    - {id: L8, colour: [11, 217, 86],  x: 31.5, y: 6.5, radius: 0.15, height: 1.5}
    - {id: L9, colour: [114, 11, 217], x: 37.0, y: 7.0, radius: 0.15, height: 1.5}
    - {id: L10, colour: [114, 217, 11], x: 35.0, y: 1.2, radius: 0.15, height: 1.5}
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
