# The monitor node computes the indices from the graph's messages; it has no parameters
# of its own beyond the shared ones.
monitor:
  ros__parameters: {}
