# Random clutter (seeded): 22 circles and boxes in a walled 10 m x 8 m room.
# Regenerate with config/worlds/make_maps.py.
name: clutter
bounds: [0.0, 0.0, 10.0, 8.0]
walls: true
start: [0.8, 0.8, 0.0]
goal: [9.2, 7.2]
obstacles:
- circle:
    center: [2.03, 4.0]
    radius: 0.33
- circle:
    center: [2.18, 6.74]
    radius: 0.17
- rectangle:
    center: [8.59, 4.78]
    size: [0.36, 0.23]
    yaw: 2.08
- rectangle:
    center: [3.2, 1.68]
    size: [0.54, 0.35]
    yaw: 1.61
- rectangle:
    center: [3.83, 4.59]
    size: [0.31, 0.2]
    yaw: 2.72
- rectangle:
    center: [2.18, 5.11]
    size: [0.29, 0.19]
    yaw: 0.68
- circle:
    center: [1.26, 2.08]
    radius: 0.25
- circle:
    center: [4.68, 5.22]
    radius: 0.17
- circle:
    center: [1.2, 6.17]
    radius: 0.29
- rectangle:
    center: [6.91, 2.05]
    size: [0.24, 0.15]
    yaw: 2.81
- circle:
    center: [6.82, 3.96]
    radius: 0.41
- circle:
    center: [8.53, 2.98]
    radius: 0.28
- circle:
    center: [6.97, 1.06]
    radius: 0.17
- rectangle:
    center: [7.25, 6.74]
    size: [0.27, 0.18]
    yaw: 0.45
- rectangle:
    center: [2.95, 3.09]
    size: [0.24, 0.15]
    yaw: 2.0
- circle:
    center: [5.89, 2.28]
    radius: 0.16
- rectangle:
    center: [7.42, 5.4]
    size: [0.55, 0.35]
    yaw: 0.84
- rectangle:
    center: [5.85, 4.66]
    size: [0.31, 0.2]
    yaw: 1.12
- circle:
    center: [3.72, 5.6]
    radius: 0.27
- rectangle:
    center: [5.48, 5.81]
    size: [0.4, 0.26]
    yaw: 0.2
- rectangle:
    center: [4.43, 6.25]
    size: [0.27, 0.17]
    yaw: 1.3
- rectangle:
    center: [8.8, 1.08]
    size: [0.63, 0.4]
    yaw: 0.38
