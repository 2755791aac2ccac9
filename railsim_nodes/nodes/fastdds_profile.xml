<?xml version="1.0" encoding="UTF-8" ?>
<!-- Default Fast DDS participant profile of every railsim process: a 2 s lease (announced every
     0.5 s) so that a peer killed with SIGKILL is dropped within ~2 s instead of the default ~20 s,
     during which a reliable publisher to it would stall the whole graph. Discovery range (the
     LOCALHOST default) is applied by the RMW on top of this profile. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="railsim_default_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>2</sec><nanosec>0</nanosec></leaseDuration>
          <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
