# The synthetic scene's grasper (semsuper synth): a Cartesian stage carrying a shaft with
# a roll joint, a wrist and two jaws. Lengths in metres as the camera sees them.
name: synth-grasper
tip: {joint: wrist, xyz: [0, 0, 0.0070000002160668373]}
joints:
  - {name: x, type: prismatic, parent: base, axis: [1, 0, 0], limits: [-0.10000000000000001, 0.10000000000000001]}
  - {name: y, type: prismatic, parent: x, axis: [0, 1, 0], limits: [-0.10000000000000001, 0.10000000000000001]}
  - {name: z, type: prismatic, parent: y, axis: [0, 0, 1], limits: [-0.10000000000000001, 0.10000000000000001]}
  - name: roll
    type: revolute
    parent: z
    origin: {xyz: [-0.055700672502825732, 0.050636971751406357, 0.06582806208473535], rpy: [-2.2893287079470599, -3.1415926535897931, 0.83298131879717729]}
    axis: [0, 0, 1]
    limits: [-3.1415926535897931, 3.1415926535897931]
    geometry:
      - {type: cylinder, from: [0, 0, 0], to: [0, 0, -0.11999999731779099], radius: 0.0024999999441206455}
  - {name: wrist, type: revolute, parent: roll, axis: [1, 0, 0], limits: [-1.5, 1.5]}
  - name: jaw
    type: revolute
    parent: wrist
    multiplier: 0.5
    axis: [0, 1, 0]
    limits: [0, 1.5]
    geometry:
      - {type: cylinder, from: [0, 0, 0], to: [0, 0, 0.0071021125844165853], radius: 0.00089999998454004526}
  - name: jaw2
    type: revolute
    parent: wrist
    mimic: jaw
    multiplier: -0.5
    axis: [0, 1, 0]
    geometry:
      - {type: cylinder, from: [0, 0, 0], to: [0, 0, 0.0071021125844165853], radius: 0.00089999998454004526}
