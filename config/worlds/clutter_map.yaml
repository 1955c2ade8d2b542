# The random clutter world rasterised at 4 cm (a map_server map, PNG).
# Regenerate with config/worlds/make_maps.py.
image: clutter_map.png
mode: trinary
resolution: 0.04
origin:
- -0.2
- -0.2
- 0.0
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
start:
- 0.8
- 0.8
- 0.0
goal:
- 9.2
- 7.2
