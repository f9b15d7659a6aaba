"""The base (names, angles, limits, units, parameter files, timing, compiled-kernel entries), the
recording formats (cdr, schemas, mcap_writer, mcap_io), the ROS glue (`ros/`) and the recorder
node: three layers of CONTRIBUTING.md#the-layer-rule, each importing only the ones below."""
