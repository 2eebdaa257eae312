"""The distributed run over ROS 2: the launcher and the evaluator node."""
