# Stress world (issue 10): a forest of 35 pillars (seeded), 0.1-0.25 m radius.
name: stress_forest
bounds: [0.0, 0.0, 8.0, 6.0]
start: [0.5, 0.5, 0.0]
goal: [7.5, 5.5]
robot: {body_radius_m: 0.1, safety_clearance_m: 0.03}
laser: {beams: 400, fov_deg: 360, max_range_m: 10.0}
obstacles:
  - circle: {center: [1.1, 0.92], radius: 0.16}
  - circle: {center: [1.24, 1.95], radius: 0.11}
  - circle: {center: [1.01, 3.03], radius: 0.14}
  - circle: {center: [1.09, 4.1], radius: 0.17}
  - circle: {center: [1.33, 4.89], radius: 0.2}
  - circle: {center: [2.01, 0.95], radius: 0.23}
  - circle: {center: [2.16, 2.0], radius: 0.2}
  - circle: {center: [1.98, 3.0], radius: 0.19}
  - circle: {center: [2.07, 3.71], radius: 0.23}
  - circle: {center: [2.14, 4.99], radius: 0.23}
  - circle: {center: [3.19, 1.07], radius: 0.16}
  - circle: {center: [3.22, 1.88], radius: 0.24}
  - circle: {center: [3.25, 2.74], radius: 0.12}
  - circle: {center: [2.99, 4.09], radius: 0.17}
  - circle: {center: [3.15, 4.82], radius: 0.18}
  - circle: {center: [4.0, 0.84], radius: 0.19}
  - circle: {center: [4.08, 2.06], radius: 0.2}
  - circle: {center: [4.22, 3.04], radius: 0.25}
  - circle: {center: [4.12, 3.77], radius: 0.23}
  - circle: {center: [4.24, 5.06], radius: 0.19}
  - circle: {center: [5.09, 0.78], radius: 0.22}
  - circle: {center: [5.03, 1.81], radius: 0.11}
  - circle: {center: [5.14, 3.1], radius: 0.11}
  - circle: {center: [5.12, 3.86], radius: 0.12}
  - circle: {center: [4.92, 5.01], radius: 0.23}
  - circle: {center: [5.77, 0.95], radius: 0.11}
  - circle: {center: [6.04, 1.83], radius: 0.23}
  - circle: {center: [6.14, 2.9], radius: 0.25}
  - circle: {center: [5.87, 3.73], radius: 0.19}
  - circle: {center: [5.76, 4.78], radius: 0.16}
  - circle: {center: [6.94, 0.76], radius: 0.11}
  - circle: {center: [7.05, 1.83], radius: 0.24}
  - circle: {center: [7.06, 2.85], radius: 0.17}
  - circle: {center: [6.91, 3.96], radius: 0.19}
  - circle: {center: [6.92, 4.95], radius: 0.24}
