<!-- The microcontroller's three nodes: trigger_sync (camera trigger, trigger_events), laser_controller
     (schedule, power, arming; its heartbeat feeds the lasers' watchdog) and joint_driver (stepper,
     encoder, joint_states). With device:=sim they drive the firmware inside scanner_sim
     (trigger_mode firmware); with device:=serial the microcontroller on its three serial ports
     (docs/serial_protocol.md).

       roslaunch scanner scanner_devices.launch device:=serial trigger_port:=/dev/ttyACM0
                 laser_port:=/dev/ttyACM1 joint_port:=/dev/ttyACM2 calibration:=FILE -->
<launch>
  <arg name="device" default="sim" doc="sim (scanner_sim in trigger_mode firmware) or serial"/>
  <arg name="trigger_port" default="/dev/ttyACM0" doc="serial: the trigger channel's port"/>
  <arg name="laser_port" default="/dev/ttyACM1" doc="serial: the laser channel's port"/>
  <arg name="joint_port" default="/dev/ttyACM2" doc="serial: the joint channel's port"/>
  <arg name="baud" default="115200" doc="serial: baud rate (USB CDC ignores it)"/>
  <arg name="calibration"
       doc="the calibration; the outputs and the schedule name only its lasers, and a colour in
            laser_outputs means every one of its lasers of that colour"/>
  <arg name="laser_outputs" default="[0, 1]"
       doc="what each laser output drives, a laser id or a colour (every calibrated laser of it):
            e.g. '[0, 1]' (cross-line) or '[red, yellow, green, cyan, blue, magenta]' (coded)"/>
  <arg name="schedule" default="alternate"
       doc="alternate (A, B, A, ...), alternate_ambient (and a frame with none), all, or steps
            like '0 | 1 | -'"/>
  <arg name="power_percent" default="[100, 100]"
       doc="PWM power per output, one per laser_outputs entry (an output's lasers share it)"/>
  <arg name="watchdog_s" default="0.2" doc="the firmware's laser watchdog"/>
  <arg name="rate_hz" default="20" doc="camera trigger rate"/>
  <arg name="exposure_us" default="400" doc="trigger pulse width = exposure"/>
  <arg name="sweep_speed_deg_s" default="0" doc="> 0: turn sweep_revolutions at this speed, then stop"/>
  <arg name="sweep_revolutions" default="1"/>
  <arg name="sweep_start_delay_s" default="1.0" doc="after the first encoder sample"/>
  <arg name="hold_deg" default=""
       doc="mobile mapping: hold the joint at this angle (instead of a sweep); empty: none"/>
  <arg name="swing_deg" default="0"
       doc="> 0: swing the joint back and forth from hold_deg over this many degrees"/>
  <arg name="swing_speed_deg_s" default="10" doc="the swing's speed"/>
  <arg name="exit_when_done" default="false"
       doc="stop each node at the scan's end (scan_end), its device left safe first"/>
  <arg name="respawn" default="false" doc="restart a node that exits"/>
  <arg name="retry_period_s" default="2.0" doc="between attempts to open a missing port"/>
  <arg name="wait_for_stages" default="[]"
       doc="the image chain's stages the trigger waits for before it fires the camera, once each
            hears its inputs (e.g. '[line_extractor, triangulator, accumulator]'); []: at once"/>

  <node pkg="scanner" type="trigger_sync" name="trigger_sync" output="screen" clear_params="true"
        respawn="$(arg respawn)" respawn_delay="1">
    <param name="device" value="$(arg device)"/>
    <param name="exit_when_done" value="$(arg exit_when_done)"/>
    <param name="retry_period_s" value="$(arg retry_period_s)"/>
    <param name="port" value="$(arg trigger_port)" if="$(eval device == 'serial')"/>
    <param name="baud" value="$(arg baud)"/>
    <param name="rate_hz" value="$(arg rate_hz)"/>
    <param name="exposure_us" value="$(arg exposure_us)"/>
    <param name="calibration" value="$(arg calibration)"/>
    <rosparam param="outputs" subst_value="true">$(arg laser_outputs)</rosparam>
    <rosparam param="wait_for_stages" subst_value="true">$(arg wait_for_stages)</rosparam>
  </node>

  <node pkg="scanner" type="laser_controller" name="laser_controller" output="screen" clear_params="true"
        respawn="$(arg respawn)" respawn_delay="1">
    <param name="device" value="$(arg device)"/>
    <param name="exit_when_done" value="$(arg exit_when_done)"/>
    <param name="retry_period_s" value="$(arg retry_period_s)"/>
    <param name="port" value="$(arg laser_port)" if="$(eval device == 'serial')"/>
    <param name="baud" value="$(arg baud)"/>
    <param name="calibration" value="$(arg calibration)"/>
    <param name="schedule" value="$(arg schedule)"/>
    <param name="watchdog_s" value="$(arg watchdog_s)"/>
    <rosparam param="outputs" subst_value="true">$(arg laser_outputs)</rosparam>
    <rosparam param="power_percent" subst_value="true">$(arg power_percent)</rosparam>
  </node>

  <node pkg="scanner" type="joint_driver" name="joint_driver" output="screen" clear_params="true"
        respawn="$(arg respawn)" respawn_delay="1">
    <param name="device" value="$(arg device)"/>
    <param name="exit_when_done" value="$(arg exit_when_done)"/>
    <param name="retry_period_s" value="$(arg retry_period_s)"/>
    <param name="port" value="$(arg joint_port)" if="$(eval device == 'serial')"/>
    <param name="baud" value="$(arg baud)"/>
    <param name="sweep_speed_deg_s" value="$(arg sweep_speed_deg_s)"/>
    <param name="sweep_revolutions" value="$(arg sweep_revolutions)"/>
    <param name="sweep_start_delay_s" value="$(arg sweep_start_delay_s)"/>
    <param if="$(eval hold_deg != '')" name="hold_deg" value="$(arg hold_deg)"/>
    <param name="swing_deg" value="$(arg swing_deg)"/>
    <param name="swing_speed_deg_s" value="$(arg swing_speed_deg_s)"/>
  </node>
</launch>
