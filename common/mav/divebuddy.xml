<?xml version="1.0"?>
<!-- SPDX-License-Identifier: Apache-2.0 -->
<!-- The divebuddy MAVLink dialect: the common set plus only what it cannot say. -->
<mavlink>
  <include>common.xml</include>
  <version>3</version>
  <dialect>0</dialect>
  <enums>
    <enum name="DIVEBUDDY_MODE">
      <description>The control stack's modes: HEARTBEAT custom_mode, and what DO_SET_MODE (param2) and SET_MODE ask for (docs/control.md).</description>
      <entry value="0" name="DIVEBUDDY_MODE_BOOT"><description>Waiting for the sensors; drives off.</description></entry>
      <entry value="1" name="DIVEBUDDY_MODE_DISARMED"><description>Drives off; the robot floats.</description></entry>
      <entry value="2" name="DIVEBUDDY_MODE_IDLE"><description>Armed, legs zeroed and held at rest.</description></entry>
      <entry value="3" name="DIVEBUDDY_MODE_SWIM"><description>Swim gait under depth and attitude hold.</description></entry>
      <entry value="4" name="DIVEBUDDY_MODE_HOVER"><description>Station keeping.</description></entry>
      <entry value="5" name="DIVEBUDDY_MODE_SURFACE"><description>Swim to the surface and stay there.</description></entry>
      <entry value="6" name="DIVEBUDDY_MODE_WALK"><description>Walk on land or the seabed.</description></entry>
      <entry value="7" name="DIVEBUDDY_MODE_FAULT"><description>Latched stop; DISARM to leave it.</description></entry>
    </enum>
    <enum name="DIVEBUDDY_OPERATOR_KIND">
      <description>What an operator line is, so the console and OLED can place it.</description>
      <entry value="0" name="DIVEBUDDY_OPERATOR_INFO"><description>A plain event line.</description></entry>
      <entry value="1" name="DIVEBUDDY_OPERATOR_TOKEN"><description>A RoboChat token was read and accepted.</description></entry>
      <entry value="2" name="DIVEBUDDY_OPERATOR_PROGRAM"><description>The program as parsed so far.</description></entry>
      <entry value="3" name="DIVEBUDDY_OPERATOR_PROMPT"><description>The robot asks the diver to confirm (YES/NO).</description></entry>
      <entry value="4" name="DIVEBUDDY_OPERATOR_CLEAR"><description>Clear the display.</description></entry>
    </enum>
  </enums>
  <messages>
    <message id="42100" name="DIVEBUDDY_LOOP_STATS">
      <description>Timing of one periodic job of the control loop (or of the whole tick, job = 255) over the last report interval.</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Time of the report.</field>
      <field type="uint32_t" name="count">Runs measured.</field>
      <field type="uint32_t" name="min_ns" units="ns">Shortest run.</field>
      <field type="uint32_t" name="mean_ns" units="ns">Mean run.</field>
      <field type="uint32_t" name="p99_ns" units="ns">99th percentile (histogram bin upper edge).</field>
      <field type="uint32_t" name="max_ns" units="ns">Longest run.</field>
      <field type="uint32_t" name="budget_ns" units="ns">The job's time budget from the job table.</field>
      <field type="uint32_t" name="overruns">Runs over budget (whole tick: periods missed and skipped).</field>
      <field type="uint8_t" name="job">Index in the job table; 255 = the whole tick.</field>
      <field type="char[16]" name="name">Job name.</field>
    </message>
    <message id="42101" name="DIVEBUDDY_OPERATOR_TEXT">
      <description>A line for the operator: the control stack prints it on its serial console, shows it on the OLED and mirrors it as STATUSTEXT.  The vision stack sends token acknowledgements, programs and prompts this way.</description>
      <field type="uint8_t" name="target_system">System ID.</field>
      <field type="uint8_t" name="target_component">Component ID.</field>
      <field type="uint8_t" name="kind" enum="DIVEBUDDY_OPERATOR_KIND">What the line is.</field>
      <field type="char[50]" name="text">The line (not NUL-terminated when full).</field>
    </message>
  </messages>
</mavlink>
