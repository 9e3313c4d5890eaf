# A tiny grid search for the cluster-recipe test (tests/cli/cluster_recipes.sh):
# the acceleration event's top speed, 3 grid points plus the start.
name: accel_grid
scenario: ../../../scenarios/acceleration.yaml
tracks: stock:acceleration
parameters:
  autonomy.speed.max_speed_mps: {min: 10, max: 25, start: 12}
budget: {evaluations: 4}
optimizer: grid
grid_points: 3
