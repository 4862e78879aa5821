<?xml version="1.0" encoding="UTF-8"?>
<!-- Test routes on CARLA Town02 in CARLA world coordinates (y = -OpenDRIVE y): routes 0 and 1 in the
     leaderboard 1.0 format (waypoints with yaw), routes 2 and 3 in the leaderboard 2.0 format (positions,
     scenarios that covlm does not run). Written for tests/test_leaderboard.py. -->
<routes>
   <route id="0" town="Town02">
      <waypoint pitch="0.0" roll="0.0" x="113.9" y="240.9" yaw="0.0" z="0.0"/>
      <waypoint pitch="0.0" roll="0.0" x="155.3" y="240.9" yaw="0.0" z="0.0"/>
      <waypoint pitch="0.0" roll="0.0" x="189.7" y="250.3" yaw="90.0" z="0.0"/>
      <waypoint pitch="0.0" roll="0.0" x="189.7" y="291.7" yaw="90.0" z="0.0"/>
   </route>
   <route id="1" town="town02">
      <waypoint pitch="0.0" roll="0.0" x="193.7" y="263.4" yaw="270.0" z="0.0"/>
      <waypoint pitch="0.0" roll="0.0" x="170.7" y="236.9" yaw="180.0" z="0.0"/>
      <waypoint pitch="0.0" roll="0.0" x="136.1" y="224.0" yaw="270.1" z="0.0"/>
   </route>
   <route id="2" town="Town02">
      <waypoints>
         <position x="-7.4" y="220.0" z="0.5"/>
         <position x="-7.4" y="295.5" z="0.5"/>
         <position x="45.9" y="285.4" z="0.5"/>
      </waypoints>
      <scenarios>
         <scenario name="HardBreakRoute_1" type="HardBreakRoute">
            <trigger_point x="-7.4" y="295.5" z="0.5" yaw="89.2"/>
         </scenario>
      </scenarios>
   </route>
   <route id="3" town="Town02">
      <waypoints>
         <position x="113.9" y="240.9" z="0.5"/>
         <position x="175.0" y="240.9" z="0.5"/>
         <position x="189.7" y="291.7" z="0.5"/>
      </waypoints>
   </route>
</routes>
