<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile of the nodes that move camera images (camera_node, pbvs_node; hydro_common.node
     .use_dds_profile sets FASTRTPS_DEFAULT_PROFILES_FILE to this file unless it is set already).
     A 0.9–1.2 MB image travels as many fragments; when one is lost (a full socket or shared-memory
     queue), a reliable writer resends it only after its reader's NACK, which follows the writer's
     heartbeat — by default every 3 s. Measured in the four-process PBVS loop (lockstep): frames
     arrived up to 3 s late, so the PBVS node's frame_timeout (1 s) declared them lost; with a
     20 ms heartbeat and a 1 ms NACK response none were lost in 1 000 steps. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="hydro_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod>
      <nackResponseDelay><sec>0</sec><nanosec>1000000</nanosec></nackResponseDelay>
    </times>
  </data_writer>
</profiles>
