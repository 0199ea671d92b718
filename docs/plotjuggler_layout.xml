<?xml version='1.0' encoding='UTF-8'?>
<!-- uav_prop: PlotJuggler layout (File > Load layout); data: an MCAP bag (DataLoad MCAP) or live
     topics (ROS2 Topic Subscriber). See docs/ros.md "Watching it". -->
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab tab_name="estimate" containers="1">
   <Container>
    <DockSplitter orientation="-" sizes="0.333333;0.333333;0.333333" count="3">
     <DockArea name="SOC">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY min="0" max="1"/>
       <curve name="/uav_prop/endurance/soc" color="#1f77b4"/>
       <curve name="/uav_prop/endurance/soc_std" color="#ff7f0e"/>
       <curve name="/uav_prop/endurance/reserve_soc" color="#2ca02c"/>
      </plot>
     </DockArea>
     <DockArea name="Endurance [s]">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/uav_prop/endurance/endurance_s" color="#1f77b4"/>
       <curve name="/uav_prop/endurance/endurance_lower_s" color="#ff7f0e"/>
       <curve name="/uav_prop/endurance/endurance_upper_s" color="#2ca02c"/>
       <curve name="/uav_prop/plan_forecast/point_of_no_return_s" color="#d62728"/>
      </plot>
     </DockArea>
     <DockArea name="Range [m]">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/uav_prop/endurance/range_m" color="#1f77b4"/>
       <curve name="/uav_prop/endurance/range_lower_m" color="#ff7f0e"/>
       <curve name="/uav_prop/endurance/range_upper_m" color="#2ca02c"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab tab_name="model vs measured" containers="1">
   <Container>
    <DockSplitter orientation="-" sizes="0.250000;0.250000;0.250000;0.250000" count="4">
     <DockArea name="Voltage [V]">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/battery/voltage" color="#1f77b4"/>
       <curve name="/uav_prop/estimator_state/predicted_voltage_v" color="#ff7f0e"/>
       <curve name="/uav_prop/propulsion_state/esc/input_voltage_v" color="#2ca02c"/>
      </plot>
     </DockArea>
     <DockArea name="Power [W]">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/uav_prop/propulsion_state/predicted_battery_power_w" color="#1f77b4"/>
       <curve name="/uav_prop/endurance/power_draw_w" color="#ff7f0e"/>
      </plot>
     </DockArea>
     <DockArea name="Efficiencies">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY min="0" max="1"/>
       <curve name="/uav_prop/propulsion_state/propeller/efficiency" color="#1f77b4"/>
       <curve name="/uav_prop/propulsion_state/motor/efficiency" color="#ff7f0e"/>
       <curve name="/uav_prop/propulsion_state/esc/efficiency" color="#2ca02c"/>
       <curve name="/uav_prop/propulsion_state/overall_efficiency" color="#d62728"/>
      </plot>
     </DockArea>
     <DockArea name="EKF innovation [V]">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/uav_prop/estimator_state/innovation_v" color="#1f77b4"/>
       <curve name="/uav_prop/estimator_state/innovation_std_v" color="#ff7f0e"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab tab_name="track" containers="1">
   <Container>
    <DockSplitter orientation="-" sizes="1" count="1">
     <DockArea name="Track">
      <plot mode="XYPlot" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/uav_prop/navigation/longitude_deg[X];/uav_prop/navigation/latitude_deg[Y]" curve_x="/uav_prop/navigation/longitude_deg" curve_y="/uav_prop/navigation/latitude_deg" color="#1f77b4"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0"/>
 </tabbed_widget>
 <use_relative_time_offset enabled="1"/>
 <Plugins>
  <plugin ID="DataLoad MCAP"/>
  <plugin ID="ROS2 Topic Subscriber">
   <use_header_stamp value="false"/>
   <discard_large_arrays value="true"/>
   <max_array_size value="100"/>
   <boolean_strings_to_number value="true"/>
   <remove_suffix_from_strings value="true"/>
   <selected_topics value="/uav_prop/endurance;/uav_prop/propulsion_state;/battery;/uav_prop/estimator_state;/uav_prop/navigation;/uav_prop/plan_forecast;/uav_prop/flight_condition;/diagnostics"/>
  </plugin>
 </Plugins>
 <previouslyLoaded_Datafiles/>
 <previouslyLoaded_Streamer name="ROS2 Topic Subscriber"/>
 <customMathEquations/>
 <snippets/>
</root>
