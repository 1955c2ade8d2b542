# A 5 x 5 maze of 1.2 m cells (a map_server map, PGM).
# Regenerate with config/worlds/make_maps.py.
image: maze.pgm
mode: trinary
resolution: 0.05
origin:
- -1.3
- -2.3
- 0.0
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
start:
- -0.4
- -1.4
- 0.0
goal:
- 4.4
- 3.4
