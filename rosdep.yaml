# rosdep keys that ros/rosdistro (rosdep/python.yaml) does not define, for the Python
# packages the swarm packages import. Each installs the PyPI package that requirements.txt
# pins. To use them with rosdep on a full ROS 2 install:
#   echo "yaml file://$PWD/rosdep.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/50-swarm.list
#   rosdep update && rosdep install --from-paths . --ignore-src -y
python3-dask-distributed-pip:
  debian:
    pip:
      packages: ["dask[distributed]"]
  ubuntu:
    pip:
      packages: ["dask[distributed]"]
python3-imageio-ffmpeg-pip:
  debian:
    pip:
      packages: [imageio-ffmpeg]
  ubuntu:
    pip:
      packages: [imageio-ffmpeg]
python3-mcap-pip:
  debian:
    pip:
      packages: [mcap]
  ubuntu:
    pip:
      packages: [mcap]
python3-pymunk-pip:
  debian:
    pip:
      packages: [pymunk]
  ubuntu:
    pip:
      packages: [pymunk]
