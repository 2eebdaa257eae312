"""Recording runs to MCAP bags, reading and recovering them."""
