<?xml version="1.0" encoding="UTF-8" ?>
<!-- Optional Fast DDS profile for messages over 1 MB (custom garments far beyond the default skirt): UDPv4 with
     4 MiB socket buffers and an 8 MiB shared-memory segment. Nothing needs it for correctness: the node's default
     traffic reaches a stock Fast DDS peer at full rate (README "Delivered rate to rclpy"). -->
<!-- Loaded through FASTRTPS_DEFAULT_PROFILES_FILE (`CLOTH_SIM_LARGE_MESSAGES=1 source launch_scripts/env.sh`).
     The kernel caps the sizes at net.core.rmem_max / wmem_max. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
    <transport_descriptors>
        <transport_descriptor>
            <transport_id>cloth_sim_udp_large</transport_id>
            <type>UDPv4</type>
            <sendBufferSize>4194304</sendBufferSize>
            <receiveBufferSize>4194304</receiveBufferSize>
        </transport_descriptor>
        <!-- Shared memory, as in Fast DDS's built-in set, for Fast DDS peers (rclpy) on this machine; the
             default 512 KB segment drops most 1 MB best-effort samples, 8 MiB carries them. -->
        <transport_descriptor>
            <transport_id>cloth_sim_shm</transport_id>
            <type>SHM</type>
            <segment_size>8388608</segment_size>
        </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="cloth_sim_large_messages" is_default_profile="true">
        <rtps>
            <userTransports>
                <transport_id>cloth_sim_udp_large</transport_id>
                <transport_id>cloth_sim_shm</transport_id>
            </userTransports>
            <useBuiltinTransports>false</useBuiltinTransports>
            <sendSocketBufferSize>4194304</sendSocketBufferSize>
            <listenSocketBufferSize>4194304</listenSocketBufferSize>
        </rtps>
    </participant>
</profiles>
