hexnav:
  ros__parameters:
    planner: {inflation_m: 0.4}
---
grid.size_cells:=64
planner.kind:=rule
