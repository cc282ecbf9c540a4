<?xml version="1.0" encoding="UTF-8" ?>
<!-- manyeyes timing contracts: the one place each topic role's QoS lives.
     Every topic role has a writer profile "<role>.writer" and a reader profile "<role>.reader".
     Standard policies carry deadline, latency budget, liveliness, reliability, history and
     durability. Properties carry what DDS has no policy for:
       manyeyes.period_ms   nominal publication period of the writer (periodic roles)
       manyeyes.stamp       "capture": the source timestamp is the capture stamp, so the
                            latency budget is measured from capture
       manyeyes.chain       roles of a processing chain ending here; the chain must fit
                            within this role's period
       manyeyes.motion_lag_ms  Δf the robot controller promises (alter_command)
     tools/manyeyes contracts checks this file; docs/qos-contracts.md is checked against it. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <!-- Transports: shared memory with 8 MB segments (the default 512 KB overflows with six
         300 KB frames in flight and loses frames) and UDPv4 with 4 MB socket buffers (a frame
         fragments into 64 KB datagrams; one lost fragment loses the frame). -->
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>manyeyes.shm</transport_id>
        <type>SHM</type>
        <segment_size>8388608</segment_size>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>manyeyes.udp</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="manyeyes.participant">
      <rtps>
        <userTransports>
          <transport_id>manyeyes.shm</transport_id>
          <transport_id>manyeyes.udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <!-- default 20 s is far too slow to notice a dead component -->
            <leaseDuration><sec>2</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <!-- One host of several (manyeyes run/demo --transport udp, demo --hosts): UDPv4 only.
         Shared memory and data-sharing do not cross a PC (and network namespaces on one PC
         share /dev/shm, so they would silently bypass the network); writers and readers then
         have data-sharing off too. -->
    <participant profile_name="manyeyes.participant.udp">
      <rtps>
        <userTransports>
          <transport_id>manyeyes.udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>2</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <!-- camera_frame: One unkeyed topic per camera. Δs = 33.3 ms frame period (30 Hz, shared vertical sync). Best effort: a late frame is worthless. Keep last 2: the seed's double buffer. Budget: capture stamp to delivery (Δs itself is spent before the stamp). -->
    <data_writer profile_name="camera_frame.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>2</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>50000000</nanosec></period></deadline>
        <latencyBudget><duration><sec>0</sec><nanosec>10000000</nanosec></duration></latencyBudget>
        <liveliness><kind>MANUAL_BY_TOPIC</kind><lease_duration><sec>0</sec><nanosec>100000000</nanosec></lease_duration></liveliness>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
      <propertiesPolicy>
        <properties>
          <property><name>manyeyes.period_ms</name><value>33.333</value></property>
          <property><name>manyeyes.stamp</name><value>capture</value></property>
        </properties>
      </propertiesPolicy>
    </data_writer>
    <data_reader profile_name="camera_frame.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>2</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>50000000</nanosec></period></deadline>
        <latencyBudget><duration><sec>0</sec><nanosec>10000000</nanosec></duration></latencyBudget>
        <liveliness><kind>MANUAL_BY_TOPIC</kind><lease_duration><sec>0</sec><nanosec>100000000</nanosec></lease_duration></liveliness>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <!-- camera_info: Calibration of one camera: on change, durable for late joiners. -->
    <data_writer profile_name="camera_info.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness><kind>AUTOMATIC</kind></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="camera_info.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness><kind>AUTOMATIC</kind></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <!-- joint_state: Controller state every trajectory cycle (16 ms, chapter 2); deadline 2x the cycle for the 1 ms timer and 2-core jitter; budget half a cycle. -->
    <data_writer profile_name="joint_state.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>32000000</nanosec></period></deadline>
        <latencyBudget><duration><sec>0</sec><nanosec>8000000</nanosec></duration></latencyBudget>
        <liveliness><kind>MANUAL_BY_TOPIC</kind><lease_duration><sec>0</sec><nanosec>100000000</nanosec></lease_duration></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
      <propertiesPolicy>
        <properties>
          <property><name>manyeyes.period_ms</name><value>16</value></property>
        </properties>
      </propertiesPolicy>
    </data_writer>
    <data_reader profile_name="joint_state.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>32000000</nanosec></period></deadline>
        <latencyBudget><duration><sec>0</sec><nanosec>8000000</nanosec></duration></latencyBudget>
        <liveliness><kind>MANUAL_BY_TOPIC</kind><lease_duration><sec>0</sec><nanosec>100000000</nanosec></lease_duration></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <!-- object_detections: Once per frame set. Stamped with the frame set's capture time, so the budget is capture to detection: our Δs transfer + Δu (63 ms in the seed). -->
    <data_writer profile_name="object_detections.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>70000000</nanosec></period></deadline>
        <latencyBudget><duration><sec>0</sec><nanosec>30000000</nanosec></duration></latencyBudget>
        <liveliness><kind>MANUAL_BY_TOPIC</kind><lease_duration><sec>0</sec><nanosec>200000000</nanosec></lease_duration></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
      <propertiesPolicy>
        <properties>
          <property><name>manyeyes.period_ms</name><value>33.333</value></property>
          <property><name>manyeyes.stamp</name><value>capture</value></property>
        </properties>
      </propertiesPolicy>
    </data_writer>
    <data_reader profile_name="object_detections.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>70000000</nanosec></period></deadline>
        <latencyBudget><duration><sec>0</sec><nanosec>30000000</nanosec></duration></latencyBudget>
        <liveliness><kind>MANUAL_BY_TOPIC</kind><lease_duration><sec>0</sec><nanosec>200000000</nanosec></lease_duration></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <!-- protective_field: The protective field (docs/safety.md): the regions of a coarse visual hull of the whole cell, carved from the same frame set as object_detections and published with them, capture-stamped. The robot's supervisor measures the separation of anything that is neither the arm nor a part from it; its reaction time (S_p's T_r) counts Δs, this budget, the supervisor's Δc tick and Δf. Its deadline is the supervisor's lease on it: a field older than that, and the robot holds. -->
    <data_writer profile_name="protective_field.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>70000000</nanosec></period></deadline>
        <latencyBudget><duration><sec>0</sec><nanosec>30000000</nanosec></duration></latencyBudget>
        <liveliness><kind>MANUAL_BY_TOPIC</kind><lease_duration><sec>0</sec><nanosec>200000000</nanosec></lease_duration></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
      <propertiesPolicy>
        <properties>
          <property><name>manyeyes.period_ms</name><value>33.333</value></property>
          <property><name>manyeyes.stamp</name><value>capture</value></property>
          <!-- which cameras must have carved a field before it renews the robot's lease on it:
               all (every camera of the cell config) or a number of cameras; whatever it is,
               space only a camera that did not carve could have cleared counts as occupied -->
          <property><name>manyeyes.field_coverage</name><value>all</value></property>
        </properties>
      </propertiesPolicy>
    </data_writer>
    <data_reader profile_name="protective_field.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>70000000</nanosec></period></deadline>
        <latencyBudget><duration><sec>0</sec><nanosec>30000000</nanosec></duration></latencyBudget>
        <liveliness><kind>MANUAL_BY_TOPIC</kind><lease_duration><sec>0</sec><nanosec>200000000</nanosec></lease_duration></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <!-- occupancy_map: The OctoMap of the cell at a lower rate for viewers and recorders. -->
    <data_writer profile_name="occupancy_map.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <deadline><period><sec>0</sec><nanosec>400000000</nanosec></period></deadline>
        <latencyBudget><duration><sec>0</sec><nanosec>100000000</nanosec></duration></latencyBudget>
        <liveliness><kind>AUTOMATIC</kind></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
      <propertiesPolicy>
        <properties>
          <property><name>manyeyes.period_ms</name><value>200</value></property>
          <property><name>manyeyes.stamp</name><value>capture</value></property>
        </properties>
      </propertiesPolicy>
    </data_writer>
    <data_reader profile_name="occupancy_map.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <deadline><period><sec>0</sec><nanosec>400000000</nanosec></period></deadline>
        <latencyBudget><duration><sec>0</sec><nanosec>100000000</nanosec></duration></latencyBudget>
        <liveliness><kind>AUTOMATIC</kind></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <!-- tracked_object: Kalman state on the synchronous tracking line, Δq = 40 ms. The processing chain capture -> detection -> tracked state must fit in one tracking period. -->
    <data_writer profile_name="tracked_object.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>60000000</nanosec></period></deadline>
        <latencyBudget><duration><sec>0</sec><nanosec>5000000</nanosec></duration></latencyBudget>
        <liveliness><kind>MANUAL_BY_TOPIC</kind><lease_duration><sec>0</sec><nanosec>200000000</nanosec></lease_duration></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
      <propertiesPolicy>
        <properties>
          <property><name>manyeyes.period_ms</name><value>40</value></property>
          <property><name>manyeyes.chain</name><value>camera_frame object_detections tracked_object</value></property>
        </properties>
      </propertiesPolicy>
    </data_writer>
    <data_reader profile_name="tracked_object.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>60000000</nanosec></period></deadline>
        <latencyBudget><duration><sec>0</sec><nanosec>5000000</nanosec></duration></latencyBudget>
        <liveliness><kind>MANUAL_BY_TOPIC</kind><lease_duration><sec>0</sec><nanosec>200000000</nanosec></lease_duration></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <!-- alter_command: Alter at Δc = 4 ms. Reliable, keep last 13 (the reader's 50 ms lease of Alters): Alter is relative and cumulative, a lost command shifts every later goal (the robot alarms the gap, alter_lost, and holds); a stalled reader never blocks the commander's Δc tick: a write waits at most Δc (max_blocking_time), and one that cannot is write_failed. Short lease: the robot must notice a dead commander. Budget 3 ms: a command must arrive before the next is issued. Δf, the controller's motion lag, is part of this contract: the robot completes a motion Δf after the last command. -->
    <data_writer profile_name="alter_command.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>13</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>4000000</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>8000000</nanosec></period></deadline>
        <latencyBudget><duration><sec>0</sec><nanosec>3000000</nanosec></duration></latencyBudget>
        <liveliness><kind>MANUAL_BY_TOPIC</kind><lease_duration><sec>0</sec><nanosec>50000000</nanosec></lease_duration></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
        <ownership><kind>EXCLUSIVE</kind></ownership>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
      <propertiesPolicy>
        <properties>
          <property><name>manyeyes.period_ms</name><value>4</value></property>
          <property><name>manyeyes.motion_lag_ms</name><value>130</value></property>
          <!-- one commander at a time: the robot obeys the writer started first (its strength
               falls with its start time) until its liveliness lease ends -->
          <property><name>manyeyes.ownership</name><value>first_writer</value></property>
        </properties>
      </propertiesPolicy>
    </data_writer>
    <data_reader profile_name="alter_command.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>13</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>8000000</nanosec></period></deadline>
        <latencyBudget><duration><sec>0</sec><nanosec>3000000</nanosec></duration></latencyBudget>
        <liveliness><kind>MANUAL_BY_TOPIC</kind><lease_duration><sec>0</sec><nanosec>50000000</nanosec></lease_duration></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
        <ownership><kind>EXCLUSIVE</kind></ownership>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <!-- alarm: Contract violations and faults: reliable, durable so a late monitor sees recent ones. -->
    <data_writer profile_name="alarm.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>100</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness><kind>AUTOMATIC</kind></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
      <!-- What the robot's supervisor does about each alarm kind (docs/safety.md): log, hold (bring the
           tool to rest, resume when the episode ends and every input is fresh) or protective_stop
           (latched: resume only when the cause has been clear for robot.protective_clear_s). Every
           kind of the registry is listed; the supervisor's own leases cover the rest (a stale
           input holds whatever alarm announced it). -->
      <propertiesPolicy>
        <properties>
          <property><name>manyeyes.reaction.deadline_missed_offered</name><value>log</value></property>
          <property><name>manyeyes.reaction.deadline_missed_requested</name><value>log</value></property>
          <property><name>manyeyes.reaction.liveliness_lost</name><value>log</value></property>
          <property><name>manyeyes.reaction.writer_not_alive</name><value>log</value></property>
          <property><name>manyeyes.reaction.incompatible_qos</name><value>log</value></property>
          <property><name>manyeyes.reaction.latency_budget</name><value>log</value></property>
          <property><name>manyeyes.reaction.sample_lost</name><value>log</value></property>
          <property><name>manyeyes.reaction.sample_rejected</name><value>log</value></property>
          <property><name>manyeyes.reaction.period_overrun</name><value>log</value></property>
          <property><name>manyeyes.reaction.write_failed</name><value>log</value></property>
          <property><name>manyeyes.reaction.frame_set_dropped</name><value>log</value></property>
          <property><name>manyeyes.reaction.robot_pose_unknown</name><value>log</value></property>
          <property><name>manyeyes.reaction.processing_over_budget</name><value>log</value></property>
          <property><name>manyeyes.reaction.camera_dropped</name><value>log</value></property>
          <property><name>manyeyes.reaction.camera_uncalibrated</name><value>log</value></property>
          <!-- cameras that plug in: one beyond occupancy.max_cameras is not fused; a second
               publisher of a camera id is refused while the first delivers: both logged, the
               fusion goes on with the cameras it has -->
          <property><name>manyeyes.reaction.camera_refused</name><value>log</value></property>
          <property><name>manyeyes.reaction.duplicate_camera</name><value>log</value></property>
          <property><name>manyeyes.reaction.detections_truncated</name><value>log</value></property>
          <property><name>manyeyes.reaction.malformed_sample</name><value>log</value></property>
          <property><name>manyeyes.reaction.background_missing</name><value>log</value></property>
          <property><name>manyeyes.reaction.background_unreadable</name><value>log</value></property>
          <property><name>manyeyes.reaction.background_mismatch</name><value>log</value></property>
          <property><name>manyeyes.reaction.calibration_unreadable</name><value>log</value></property>
          <property><name>manyeyes.reaction.grab_failed</name><value>log</value></property>
          <property><name>manyeyes.reaction.source_ended</name><value>log</value></property>
          <property><name>manyeyes.reaction.no_reader</name><value>log</value></property>
          <property><name>manyeyes.reaction.track_reacquired</name><value>log</value></property>
          <property><name>manyeyes.reaction.alter_rejected</name><value>log</value></property>
          <property><name>manyeyes.reaction.alter_lost</name><value>hold</value></property>
          <property><name>manyeyes.reaction.intercept_constraint</name><value>log</value></property>
          <property><name>manyeyes.reaction.record_dropped</name><value>log</value></property>
          <property><name>manyeyes.reaction.viewer_dropped</name><value>log</value></property>
          <property><name>manyeyes.reaction.record_priority</name><value>log</value></property>
          <property><name>manyeyes.reaction.replay_undecodable</name><value>log</value></property>
          <property><name>manyeyes.reaction.handler_failed</name><value>protective_stop</value></property>
          <property><name>manyeyes.reaction.input_dropped</name><value>log</value></property>
          <property><name>manyeyes.reaction.input_stale</name><value>hold</value></property>
          <property><name>manyeyes.reaction.protective_stop</name><value>protective_stop</value></property>
          <!-- the robot's own: it takes an uncovered field as no field (a hold at the field's lease) -->
          <property><name>manyeyes.reaction.field_coverage</name><value>hold</value></property>
          <!-- a step of the synchronised clock: stamps of before and after it do not compare -->
          <property><name>manyeyes.reaction.clock_step</name><value>hold</value></property>
          <property><name>manyeyes.reaction.robot_fault</name><value>protective_stop</value></property>
          <property><name>manyeyes.reaction.supervisor_resumed</name><value>log</value></property>
          <property><name>manyeyes.reaction.intrusion</name><value>protective_stop</value></property>
          <property><name>manyeyes.reaction.track_lost</name><value>log</value></property>
          <property><name>manyeyes.reaction.region_rejected</name><value>log</value></property>
          <property><name>manyeyes.reaction.plan_refused</name><value>log</value></property>
          <property><name>manyeyes.reaction.goal_resync</name><value>log</value></property>
          <!-- a host whose clock is off makes every lease and age wrong: hold while it lasts -->
          <property><name>manyeyes.reaction.clock_offset</name><value>hold</value></property>
          <!-- refused by DDS Security before it could publish anything: logged -->
          <property><name>manyeyes.reaction.unauthorized_participant</name><value>log</value></property>
          <!-- a second commander is ignored by ownership while the first lives: logged -->
          <property><name>manyeyes.reaction.second_writer</name><value>log</value></property>
          <!-- how far ahead of a reader's clock a sample's source stamp may be before clock_offset:
               chrony on a LAN keeps hosts within a few hundred microseconds (docs/deployment.md) -->
          <property><name>manyeyes.clock_tolerance_ms</name><value>2</value></property>
        </properties>
      </propertiesPolicy>
    </data_writer>
    <data_reader profile_name="alarm.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>100</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness><kind>AUTOMATIC</kind></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <!-- sim_truth: Simulation ground truth, for rendering and evaluation only. -->
    <data_writer profile_name="sim_truth.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness><kind>AUTOMATIC</kind></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
      <propertiesPolicy>
        <properties>
          <property><name>manyeyes.period_ms</name><value>16</value></property>
        </properties>
      </propertiesPolicy>
    </data_writer>
    <data_reader profile_name="sim_truth.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness><kind>AUTOMATIC</kind></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <!-- lamp: The calibration lamp: on change (off, on, blinking with a schedule), durable so a camera that joins late renders it. -->
    <data_writer profile_name="lamp.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness><kind>AUTOMATIC</kind></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="lamp.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness><kind>AUTOMATIC</kind></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <!-- supervisor_status: The robot's supervisor state (docs/safety.md), at every change and every 100 ms. Reliable and transient local: a commander or monitor that joins late learns at once whether the robot runs. Deadline twice the period. -->
    <data_writer profile_name="supervisor_status.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <deadline><period><sec>0</sec><nanosec>200000000</nanosec></period></deadline>
        <liveliness><kind>AUTOMATIC</kind></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
      <propertiesPolicy>
        <properties>
          <property><name>manyeyes.period_ms</name><value>100</value></property>
        </properties>
      </propertiesPolicy>
    </data_writer>
    <data_reader profile_name="supervisor_status.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <deadline><period><sec>0</sec><nanosec>200000000</nanosec></period></deadline>
        <liveliness><kind>AUTOMATIC</kind></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
  </profiles>
</dds>
