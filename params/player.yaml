# The player node publishes recorded topics from a bag in place of the node that made
# them. The launcher starts it with --play BAG --topics T,T.
player:
  ros__parameters:
    # The bag directory.
    bag: ""
    # Topics to publish: road_profile, car_state, damper_command, damper_state, /clock.
    topics: [road_profile]
    # The topic that shows how far the graph is: /clock, or a data topic such as
    # damper_state when the player stands in for the plant.
    pace_topic: /clock
    # Steps published ahead of the graph.
    lead_steps: 100
