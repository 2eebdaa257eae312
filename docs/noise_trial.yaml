# 5% sensing noise and 10% message loss, as on real r-one robots (issue: faults)
bearing_noise: 0.05     # rad
distance_noise: 0.05    # relative
heading_noise: 0.05     # rad
message_loss: 0.1       # per link and tick
neighbour_timeout: 3    # ticks a neighbour whose messages are lost is kept (the default)
