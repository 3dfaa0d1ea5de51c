<?xml version="1.0"?>
<!-- The one MAVLink 2 dialect of the SUR IV stack: common.xml plus the project's messages.
     C (firmware) and Python (host) are generated from this file by pymavlink's mavgen at
     build time (tools/gen_mavlink.py); nothing generated is committed.
     Message ids 43000-43009 are used by no public dialect shipped with pymavlink 2.4.50. -->
<mavlink>
  <include>common.xml</include>
  <version>3</version>
  <dialect>43</dialect>
  <enums>
    <enum name="SUR_MODE">
      <description>What the SUR IV autopilot is doing.</description>
      <entry value="0" name="SUR_MODE_IDLE"><description>Disarmed or armed and waiting; thrusters off.</description></entry>
      <entry value="1" name="SUR_MODE_MISSION"><description>Swimming the stored mission.</description></entry>
      <entry value="2" name="SUR_MODE_HOLD"><description>Holding position and depth (mission paused or stopped).</description></entry>
      <entry value="3" name="SUR_MODE_DONE"><description>Mission complete, back at the start.</description></entry>
      <entry value="4" name="SUR_MODE_FAULT"><description>A sensor or internal fault stopped the thrusters.</description></entry>
    </enum>
    <enum name="SUR_OBSTACLE_FLAGS" bitmask="true">
      <description>Properties of an obstacle report.</description>
      <entry value="1" name="SUR_OBSTACLE_FLAGS_DYNAMIC"><description>The obstacle moves (its velocity is significant against its uncertainty).</description></entry>
      <entry value="2" name="SUR_OBSTACLE_FLAGS_LOST"><description>The track was lost in this frame; the report is the last estimate.</description></entry>
    </enum>
    <enum name="SUR_AVOID_STATE">
      <description>Velocity-obstacle avoidance state (paper section 3.1-3.2).</description>
      <entry value="0" name="SUR_AVOID_STATE_CLEAR"><description>No obstacle in conflict: following the planned track.</description></entry>
      <entry value="1" name="SUR_AVOID_STATE_WATCH"><description>In conflict, time to the zone above k*max(tL, tR): not yet avoiding.</description></entry>
      <entry value="2" name="SUR_AVOID_STATE_AVOID"><description>Conventional zone: timed avoidance manoeuvre in progress.</description></entry>
      <entry value="3" name="SUR_AVOID_STATE_EMERGENCY"><description>Emergency zone: immediate avoidance.</description></entry>
      <entry value="4" name="SUR_AVOID_STATE_DEPTH"><description>Avoiding by a depth change.</description></entry>
      <entry value="5" name="SUR_AVOID_STATE_GIVE_WAY"><description>Holding still, facing the obstacle, to let it cross ahead: it crosses the course and the side behind it cannot be reached.</description></entry>
    </enum>
    <enum name="SUR_SIGNING_STATE">
      <description>MAVLink 2 signing on the host link (docs/firmware.md, "Signing").</description>
      <entry value="0" name="SUR_SIGNING_STATE_NONE"><description>No key: every message is obeyed, nothing is signed.</description></entry>
      <entry value="1" name="SUR_SIGNING_STATE_ACTIVE"><description>A key is set: messages that change state must be signed with it; outgoing frames are signed.</description></entry>
      <entry value="2" name="SUR_SIGNING_STATE_LOCKED"><description>The key record in EEPROM is damaged (a write cut short): nothing that changes state is obeyed until the jumper removes the key.</description></entry>
    </enum>
    <enum name="SUR_SIGNING_FLAGS" bitmask="true">
      <entry value="1" name="SUR_SIGNING_FLAGS_JUMPER"><description>The key was removed at this boot by the key-clear jumper.</description></entry>
      <entry value="2" name="SUR_SIGNING_FLAGS_WRITING"><description>A key install or removal is being written to EEPROM.</description></entry>
    </enum>
  </enums>
  <messages>
    <message id="43000" name="SUR_OBSTACLE">
      <description>One obstacle tracked by the camera (sysid 1, compid MAV_COMP_ID_CAMERA), SI units. Position relative to the robot centre at the frame time, in the robot body frame B (x forward, y right, z down); velocity relative to the water (the robot's own motion removed with the ATTITUDE and LOCAL_POSITION_NED the autopilot sends the camera; a water current is not seen), in B axes. Without those messages the camera takes the robot as still.</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Time of the frame the estimate belongs to, in the AUTOPILOT's clock (its time since boot): the camera's frame time plus the offset autopilot_ms - camera_ms it estimates (filtered: the least delayed sample) from the time_boot_ms of the ATTITUDE messages it receives; the camera's own time since boot while it has received none. The autopilot walks the phase of its pose stream to the camera so that some message always comes in just before one of the camera's reads.</field>
      <field type="float" name="x" units="m">Obstacle centre, body x.</field>
      <field type="float" name="y" units="m">Obstacle centre, body y.</field>
      <field type="float" name="z" units="m">Obstacle centre, body z.</field>
      <field type="float" name="vx" units="m/s">Obstacle velocity relative to the water, body x axis.</field>
      <field type="float" name="vy" units="m/s">Obstacle velocity, body y.</field>
      <field type="float" name="vz" units="m/s">Obstacle velocity, body z.</field>
      <field type="float" name="radius" units="m">Radius of the obstacle's bounding sphere in the horizontal plane.</field>
      <field type="float" name="half_height" units="m">Half of the obstacle's vertical extent.</field>
      <field type="float" name="sigma_pos" units="m">1-sigma uncertainty of the position (isotropic).</field>
      <field type="float" name="sigma_vel" units="m/s">1-sigma uncertainty of the velocity (isotropic).</field>
      <field type="float" name="sigma_radius" units="m">1-sigma uncertainty of the radius.</field>
      <field type="uint8_t" name="id">Track id, stable while the camera keeps the track.</field>
      <field type="uint8_t" name="flags" enum="SUR_OBSTACLE_FLAGS" display="bitmask">SUR_OBSTACLE_FLAGS.</field>
    </message>
    <message id="43001" name="SUR_STATUS">
      <description>Autopilot status of SUR IV, sent at 1 Hz.</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Time since boot.</field>
      <field type="uint32_t" name="step_cycles" units="">CPU cycles of the longest 50 Hz core step in the last second (0 where not measured).</field>
      <field type="uint16_t" name="mission_count">Items in the stored mission.</field>
      <field type="uint16_t" name="mission_seq">Item being swum (the current waypoint).</field>
      <field type="uint16_t" name="cpu_load" units="d%">CPU busy time in the last second, per mille.</field>
      <field type="uint16_t" name="stack_free" units="bytes">Stack bytes never used since boot (high-water margin).</field>
      <field type="uint16_t" name="rx_errors">Bytes dropped or frames failed on all links since boot (overruns, CRC, framing).</field>
      <field type="uint16_t" name="eeprom_pending" units="bytes">EEPROM bytes queued and not yet programmed.</field>
      <field type="uint8_t" name="mode" enum="SUR_MODE">SUR_MODE.</field>
      <field type="uint8_t" name="avoid_state" enum="SUR_AVOID_STATE">SUR_AVOID_STATE.</field>
      <field type="uint8_t" name="reset_cause">Cause of the last reset: bit 0 power-on, 1 external, 2 brown-out, 3 watchdog (the MCUSR bits).</field>
    </message>
    <message id="43002" name="SUR_AVOIDANCE">
      <description>Velocity-obstacle avoidance status (paper section 3): the obstacle being avoided and the timing.</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Time since boot.</field>
      <field type="float" name="t_zone" units="s">Time until the robot enters the obstacle's expanded zone on its current velocity (inf if never).</field>
      <field type="float" name="t_left" units="s">Turn time tL that brings the relative velocity onto the left cone boundary.</field>
      <field type="float" name="t_right" units="s">Turn time tR for the right boundary.</field>
      <field type="float" name="clearance" units="m">Surface clearance to the obstacle (centre distance minus both radii).</field>
      <field type="float" name="yaw_cmd" units="rad">Commanded heading in W.</field>
      <field type="float" name="depth_cmd" units="m">Commanded depth in W.</field>
      <field type="uint8_t" name="obstacle_id">Track id of the obstacle the decision is about.</field>
      <field type="uint8_t" name="state" enum="SUR_AVOID_STATE">SUR_AVOID_STATE.</field>
    </message>
    <message id="43003" name="SUR_TRACK">
      <description>One entry of the autopilot's obstacle table, in the world frame W (origin at the start, x along the pool, y across, z down), SI units: a camera report (SUR_OBSTACLE) turned into W with the robot's own pose at the frame's time. Sent on the host link for the lab to watch.</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Autopilot time of the camera frame the entry comes from.</field>
      <field type="float" name="x" units="m">Obstacle centre, W x.</field>
      <field type="float" name="y" units="m">Obstacle centre, W y.</field>
      <field type="float" name="z" units="m">Obstacle centre, W z (depth).</field>
      <field type="float" name="vx" units="m/s">Obstacle velocity over the water, W x.</field>
      <field type="float" name="vy" units="m/s">Obstacle velocity over the water, W y.</field>
      <field type="float" name="vz" units="m/s">Obstacle velocity over the water, W z.</field>
      <field type="float" name="radius" units="m">Radius in the horizontal plane.</field>
      <field type="float" name="half_height" units="m">Half of the vertical extent.</field>
      <field type="float" name="sigma_pos" units="m">1-sigma position uncertainty relative to the robot (the camera's).</field>
      <field type="float" name="sigma_vel" units="m/s">1-sigma velocity uncertainty.</field>
      <field type="uint16_t" name="age_ms" units="ms">Time since the last report of this obstacle.</field>
      <field type="uint8_t" name="id">The camera's track id.</field>
      <field type="uint8_t" name="flags" enum="SUR_OBSTACLE_FLAGS" display="bitmask">SUR_OBSTACLE_FLAGS.</field>
    </message>
    <message id="43009" name="SUR_SIGNING">
      <description>MAVLink 2 signing state and the messages it refused since boot, sent at 1 Hz.</description>
      <field type="uint64_t" name="timestamp" units="">The robot's signing timestamp (10 us units since 2015-01-01).</field>
      <field type="uint32_t" name="accepted">Signed messages that change state, verified and obeyed.</field>
      <field type="uint16_t" name="refused_unsigned">Messages that change state, refused: not signed.</field>
      <field type="uint16_t" name="refused_bad">Refused: signed with another key (or damaged).</field>
      <field type="uint16_t" name="refused_replay">Refused: timestamp not newer than the last of its stream, not above the boot floor, or more than a minute old.</field>
      <field type="uint16_t" name="refused_other">Refused: no key to verify with (locked), no free stream, or a timestamp beyond the stored lease (retry once it is renewed).</field>
      <field type="uint8_t" name="state" enum="SUR_SIGNING_STATE">SUR_SIGNING_STATE.</field>
      <field type="uint8_t" name="flags" enum="SUR_SIGNING_FLAGS" display="bitmask">SUR_SIGNING_FLAGS.</field>
      <field type="uint8_t" name="streams">Signing streams (sysid, compid, link id) seen since the key was loaded.</field>
    </message>
  </messages>
</mavlink>
