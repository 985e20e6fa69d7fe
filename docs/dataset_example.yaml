# A small labelled dataset: random FACS prototype blends and two presets sampled over time, on the
# built-in head, with head turns, camera and key-light variation and mirrored copies.
# mien dataset docs/dataset_example.yaml -o faces/
schema: mien/dataset@1
seed: 7
count: 24
shard_size: 8
image: {size: [256, 256], supersample: 2}
faces: [builtin]
states:
  - {kind: facs, weight: 3, prototypes: [happiness, sadness, surprise, fear, anger, disgust], mix: [1, 2],
     intensity: [0.4, 1.0], extra_aus: [0, 1]}
  - {kind: preset, weight: 1, names: [yawn, vowel_o], time: random}
mirror: 0.5
head_pose: {yaw: [-25, 25], pitch: [-12, 12], roll: [-6, 6]}
camera: {yaw: [-20, 20], pitch: [-10, 10], fov: [22, 30], distance: [1.0, 1.15], region: face}
lighting: {yaw: [-35, 35], pitch: [-15, 15], intensity: [0.8, 1.25]}
