# A pillar forest (seeded): thin pillars on a jittered 0.8 m triangular lattice
# in a walled 10 m x 8 m room.
# Regenerate with config/worlds/make_maps.py.
name: pillar_forest
bounds: [0.0, 0.0, 10.0, 8.0]
walls: true
start: [0.6, 0.6, 0.0]
goal: [9.4, 7.4]
obstacles:
- circle:
    center: [1.25, 0.39]
    radius: 0.09
- circle:
    center: [2.08, 0.39]
    radius: 0.06
- circle:
    center: [3.02, 0.54]
    radius: 0.08
- circle:
    center: [3.68, 0.61]
    radius: 0.13
- circle:
    center: [4.58, 0.47]
    radius: 0.1
- circle:
    center: [6.05, 0.59]
    radius: 0.07
- circle:
    center: [6.94, 0.59]
    radius: 0.08
- circle:
    center: [7.79, 0.59]
    radius: 0.06
- circle:
    center: [9.28, 0.43]
    radius: 0.09
- circle:
    center: [0.97, 1.15]
    radius: 0.07
- circle:
    center: [1.75, 1.18]
    radius: 0.12
- circle:
    center: [2.44, 1.15]
    radius: 0.12
- circle:
    center: [3.3, 1.19]
    radius: 0.08
- circle:
    center: [3.98, 1.3]
    radius: 0.07
- circle:
    center: [4.98, 1.16]
    radius: 0.14
- circle:
    center: [5.68, 1.3]
    radius: 0.1
- circle:
    center: [6.44, 1.25]
    radius: 0.11
- circle:
    center: [7.34, 1.18]
    radius: 0.08
- circle:
    center: [8.13, 1.1]
    radius: 0.12
- circle:
    center: [8.93, 1.16]
    radius: 0.12
- circle:
    center: [0.43, 1.86]
    radius: 0.12
- circle:
    center: [1.27, 1.94]
    radius: 0.11
- circle:
    center: [2.21, 2.0]
    radius: 0.12
- circle:
    center: [2.97, 1.8]
    radius: 0.12
- circle:
    center: [3.78, 1.86]
    radius: 0.1
- circle:
    center: [4.5, 2.0]
    radius: 0.09
- circle:
    center: [5.28, 1.77]
    radius: 0.09
- circle:
    center: [6.13, 1.99]
    radius: 0.13
- circle:
    center: [6.86, 2.0]
    radius: 0.08
- circle:
    center: [7.78, 1.8]
    radius: 0.09
- circle:
    center: [8.4, 1.97]
    radius: 0.13
- circle:
    center: [9.21, 1.89]
    radius: 0.08
- circle:
    center: [0.9, 2.59]
    radius: 0.07
- circle:
    center: [1.79, 2.53]
    radius: 0.1
- circle:
    center: [2.39, 2.46]
    radius: 0.08
- circle:
    center: [3.26, 2.68]
    radius: 0.13
- circle:
    center: [4.1, 2.57]
    radius: 0.11
- circle:
    center: [4.99, 2.54]
    radius: 0.12
- circle:
    center: [5.68, 2.6]
    radius: 0.12
- circle:
    center: [6.5, 2.62]
    radius: 0.12
- circle:
    center: [7.18, 2.47]
    radius: 0.07
- circle:
    center: [8.03, 2.51]
    radius: 0.06
- circle:
    center: [8.83, 2.6]
    radius: 0.13
- circle:
    center: [0.46, 3.24]
    radius: 0.09
- circle:
    center: [1.34, 3.34]
    radius: 0.14
- circle:
    center: [2.07, 3.32]
    radius: 0.09
- circle:
    center: [2.98, 3.21]
    radius: 0.13
- circle:
    center: [3.7, 3.33]
    radius: 0.1
- circle:
    center: [4.46, 3.27]
    radius: 0.06
- circle:
    center: [5.19, 3.28]
    radius: 0.1
- circle:
    center: [6.18, 3.16]
    radius: 0.1
- circle:
    center: [6.9, 3.29]
    radius: 0.12
- circle:
    center: [7.71, 3.29]
    radius: 0.1
- circle:
    center: [8.53, 3.21]
    radius: 0.1
- circle:
    center: [9.34, 3.2]
    radius: 0.14
- circle:
    center: [0.96, 4.07]
    radius: 0.08
- circle:
    center: [1.69, 3.91]
    radius: 0.06
- circle:
    center: [2.38, 3.9]
    radius: 0.13
- circle:
    center: [3.22, 4.01]
    radius: 0.08
- circle:
    center: [4.0, 3.89]
    radius: 0.11
- circle:
    center: [4.9, 3.98]
    radius: 0.1
- circle:
    center: [5.65, 3.96]
    radius: 0.13
- circle:
    center: [6.43, 4.02]
    radius: 0.08
- circle:
    center: [7.23, 3.92]
    radius: 0.07
- circle:
    center: [8.2, 3.93]
    radius: 0.07
- circle:
    center: [8.78, 3.86]
    radius: 0.08
- circle:
    center: [0.48, 4.68]
    radius: 0.14
- circle:
    center: [1.39, 4.59]
    radius: 0.11
- circle:
    center: [2.2, 4.56]
    radius: 0.13
- circle:
    center: [2.88, 4.72]
    radius: 0.09
- circle:
    center: [3.73, 4.66]
    radius: 0.07
- circle:
    center: [4.56, 4.73]
    radius: 0.1
- circle:
    center: [5.27, 4.76]
    radius: 0.09
- circle:
    center: [6.19, 4.64]
    radius: 0.09
- circle:
    center: [6.87, 4.55]
    radius: 0.08
- circle:
    center: [7.64, 4.55]
    radius: 0.1
- circle:
    center: [8.49, 4.54]
    radius: 0.07
- circle:
    center: [9.4, 4.57]
    radius: 0.09
- circle:
    center: [1.01, 5.26]
    radius: 0.09
- circle:
    center: [1.77, 5.23]
    radius: 0.07
- circle:
    center: [2.6, 5.39]
    radius: 0.08
- circle:
    center: [3.3, 5.29]
    radius: 0.13
- circle:
    center: [4.21, 5.25]
    radius: 0.1
- circle:
    center: [4.82, 5.33]
    radius: 0.12
- circle:
    center: [5.75, 5.28]
    radius: 0.09
- circle:
    center: [6.48, 5.32]
    radius: 0.11
- circle:
    center: [7.37, 5.31]
    radius: 0.1
- circle:
    center: [8.0, 5.32]
    radius: 0.14
- circle:
    center: [8.9, 5.36]
    radius: 0.11
- circle:
    center: [0.52, 6.12]
    radius: 0.08
- circle:
    center: [1.26, 6.14]
    radius: 0.1
- circle:
    center: [2.21, 5.96]
    radius: 0.12
- circle:
    center: [2.89, 6.04]
    radius: 0.13
- circle:
    center: [3.61, 6.05]
    radius: 0.08
- circle:
    center: [4.46, 6.12]
    radius: 0.09
- circle:
    center: [5.37, 5.93]
    radius: 0.14
- circle:
    center: [6.21, 6.09]
    radius: 0.08
- circle:
    center: [6.94, 5.97]
    radius: 0.09
- circle:
    center: [7.59, 5.94]
    radius: 0.07
- circle:
    center: [8.42, 6.12]
    radius: 0.08
- circle:
    center: [9.38, 5.92]
    radius: 0.06
- circle:
    center: [0.79, 6.84]
    radius: 0.13
- circle:
    center: [1.58, 6.84]
    radius: 0.08
- circle:
    center: [2.44, 6.76]
    radius: 0.08
- circle:
    center: [3.41, 6.7]
    radius: 0.11
- circle:
    center: [4.12, 6.68]
    radius: 0.12
- circle:
    center: [5.02, 6.76]
    radius: 0.07
- circle:
    center: [5.77, 6.78]
    radius: 0.1
- circle:
    center: [6.54, 6.68]
    radius: 0.08
- circle:
    center: [7.3, 6.63]
    radius: 0.11
- circle:
    center: [8.02, 6.68]
    radius: 0.13
- circle:
    center: [8.92, 6.67]
    radius: 0.12
- circle:
    center: [0.62, 7.52]
    radius: 0.12
- circle:
    center: [1.26, 7.45]
    radius: 0.11
- circle:
    center: [2.0, 7.47]
    radius: 0.1
- circle:
    center: [2.91, 7.48]
    radius: 0.07
- circle:
    center: [3.63, 7.55]
    radius: 0.08
- circle:
    center: [4.44, 7.33]
    radius: 0.08
- circle:
    center: [5.31, 7.32]
    radius: 0.08
- circle:
    center: [6.04, 7.34]
    radius: 0.12
- circle:
    center: [7.01, 7.53]
    radius: 0.1
- circle:
    center: [7.6, 7.39]
    radius: 0.1
- circle:
    center: [8.47, 7.48]
    radius: 0.12
