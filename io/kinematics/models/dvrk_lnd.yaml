# A da Vinci / dVRK PSM with a large needle driver, in the shape of the dVRK's own description
# (modified DH, Craig's convention; psm-large-needle-driver): the base frame is the remote centre
# of motion (RCM); outer yaw, outer pitch, insertion, roll, wrist pitch, wrist yaw and the jaw.
# Readings as the dVRK reports them (rad, m; the jaw: its opening angle). Geometry approximate:
# an 8.4 mm shaft, a 9.1 mm wrist link, 10 mm jaws.
name: dvrk-large-needle-driver
tip: {joint: wrist_yaw, xyz: [0, 0.0102, 0]}
joints:
  - name: outer_yaw
    type: revolute
    dh: {alpha: 1.5707963267948966, a: 0, d: 0}
    offset: 1.5707963267948966
    limits: [-1.6057, 1.6057]
  - name: outer_pitch
    type: revolute
    parent: outer_yaw
    dh: {alpha: -1.5707963267948966, a: 0, d: 0}
    offset: -1.5707963267948966
    limits: [-0.9250, 0.9250]
  - name: outer_insertion
    type: prismatic
    parent: outer_pitch
    dh: {alpha: 1.5707963267948966, a: 0, theta: 0}
    offset: -0.4318
    limits: [0.0, 0.24]
  - name: outer_roll
    type: revolute
    parent: outer_insertion
    dh: {alpha: 0, a: 0, d: 0.4162}
    limits: [-3.14159, 3.14159]
    geometry:
      - {type: cylinder, from: [0, 0, 0], to: [0, 0, -0.4162], radius: 0.0042}
  - name: wrist_pitch
    type: revolute
    parent: outer_roll
    dh: {alpha: -1.5707963267948966, a: 0, d: 0}
    offset: -1.5707963267948966
    limits: [-1.5359, 1.5359]
    geometry:
      - {type: cylinder, from: [0, 0, 0], to: [0.0091, 0, 0], radius: 0.003}
  - name: wrist_yaw
    type: revolute
    parent: wrist_pitch
    dh: {alpha: -1.5707963267948966, a: 0.0091, d: 0}
    offset: -1.5707963267948966
    limits: [-1.5359, 1.5359]
  - name: jaw
    type: revolute
    parent: wrist_yaw
    multiplier: 0.5
    limits: [0, 1.5708]
    geometry:
      - {type: capsule, from: [0, 0, 0], to: [0, 0.0102, 0], radius: 0.0015}
  - name: jaw_other
    type: revolute
    parent: wrist_yaw
    mimic: jaw
    multiplier: -0.5
    geometry:
      - {type: capsule, from: [0, 0, 0], to: [0, 0.0102, 0], radius: 0.0015}
