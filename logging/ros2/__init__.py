"""The ROS 2 export of logged episodes: standard topics that rerun and Foxglove animate."""
