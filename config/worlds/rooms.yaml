# Four rooms with 0.9 m doors (a map_server map, PGM); unknown outside.
# Regenerate with config/worlds/make_maps.py.
image: rooms.pgm
mode: trinary
resolution: 0.05
origin:
- -0.5
- -0.5
- 0.0
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
start:
- 1.0
- 1.0
- 0.0
goal:
- 7.0
- 5.2
