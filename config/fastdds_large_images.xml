<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile for large raw camera images (anglenav_ros).

  rmw_fastrtps gives every process a 512 KB shared-memory segment by default; a
  best-effort sample larger than what that segment can hold is lost, so most raw
  1024x256 bgr8 frames (786 KB) never arrive.  This profile gives each participant a
  16 MB segment: five 2048x512 bgr8 frames (3.1 MB each) in flight at 30 Hz.  It
  matters most in the processes that PUBLISH images (the camera driver, the sim, the
  tracker's debug_image), but every process may use it.

  Use:   export FASTRTPS_DEFAULT_PROFILES_FILE=<share>/anglenav_ros/config/fastdds_large_images.xml
         (FASTDDS_DEFAULT_PROFILES_FILE is the name from Fast DDS 3 on; set both.)
  The launch files, the demo, the sim and tracker executables and the tests set it
  when it is unset.  See docs/ros_integration.md, "Large images and Fast DDS", for
  robots whose camera and tracker are on different hosts (UDP settings).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>anglenav_shm_16mb</transport_id>
        <type>SHM</type>
        <segment_size>16777216</segment_size>
      </transport_descriptor>
      <!-- Plain UDPv4 (Fast DDS defaults) so that nodes on other hosts are still
           reached when ROS_AUTOMATIC_DISCOVERY_RANGE is SUBNET. -->
      <transport_descriptor>
        <transport_id>anglenav_udpv4</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="anglenav_large_images" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>anglenav_shm_16mb</transport_id>
          <transport_id>anglenav_udpv4</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
