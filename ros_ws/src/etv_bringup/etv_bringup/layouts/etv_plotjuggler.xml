<?xml version='1.0' encoding='UTF-8'?>
<!-- PlotJuggler 3 layout for ETV bags and live runs (std_msgs/Float64: series <topic>/data).
     Open a bag:  ros2 run plotjuggler plotjuggler -n -d BAG/BAG_0.mcap -l etv_plotjuggler.xml -->
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab tab_name="ETV loop" containers="1">
   <Container>
    <DockSplitter orientation="|" sizes="0.5;0.5" count="2">
     <DockSplitter orientation="-" sizes="0.34;0.33;0.33" count="3">
      <DockArea name="angle [rad]: reference, measured, truth, estimate">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <range left="0" right="10" top="1.7" bottom="-0.1"/>
        <limitY/>
        <curve name="/etv/reference/data" color="#000000"/>
        <curve name="/etv/angle/data" color="#737373"/>
        <curve name="/etv/truth/angle/data" color="#1f77b4"/>
        <curve name="/etv/estimate/angle/data" color="#ff7f0e"/>
       </plot>
      </DockArea>
      <DockArea name="tracking error y_d - y [rad]">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <range left="0" right="10" top="0.01" bottom="-0.01"/>
        <limitY/>
        <curve name="tracking_error" color="#1f77b4"/>
       </plot>
      </DockArea>
      <DockArea name="voltage [V] with the 12 V supply limits">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <range left="0" right="10" top="14" bottom="-14"/>
        <limitY min="-14" max="14"/>
        <curve name="/etv/voltage/data" color="#1f77b4"/>
        <curve name="/etv/truth/voltage_applied/data" color="#d62728"/>
        <curve name="supply_plus_12V" color="#9467bd"/>
        <curve name="supply_minus_12V" color="#9467bd"/>
       </plot>
      </DockArea>
     </DockSplitter>
     <DockSplitter orientation="-" sizes="0.5;0.5" count="2">
      <DockArea name="velocity [rad/s]: truth vs estimate">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <range left="0" right="10" top="30" bottom="-30"/>
        <limitY/>
        <curve name="/etv/truth/velocity/data" color="#1f77b4"/>
        <curve name="/etv/estimate/velocity/data" color="#ff7f0e"/>
       </plot>
      </DockArea>
      <DockArea name="armature current [A] (truth)">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <range left="0" right="10" top="10" bottom="-10"/>
        <limitY/>
        <curve name="/etv/truth/current/data" color="#2ca02c"/>
       </plot>
      </DockArea>
     </DockSplitter>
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
   <selected_topics value="/etv/reference;/etv/angle;/etv/voltage;/etv/estimate/angle;/etv/estimate/velocity;/etv/truth/angle;/etv/truth/velocity;/etv/truth/current;/etv/truth/voltage_applied;/etv/truth/disturbance;/etv/power_stage;/etv/power_stage/status;/etv/sensor_1;/etv/sensor_2;/diagnostics"/>
  </plugin>
 </Plugins>
 <previouslyLoaded_Datafiles/>
 <customMathEquations>
  <snippet name="tracking_error">
   <global></global>
   <function>return value - v1</function>
   <linked_source>/etv/reference/data</linked_source>
   <additional_sources>
    <v1>/etv/angle/data</v1>
   </additional_sources>
  </snippet>
  <snippet name="supply_plus_12V">
   <global></global>
   <function>return 12</function>
   <linked_source>/etv/voltage/data</linked_source>
   <additional_sources/>
  </snippet>
  <snippet name="supply_minus_12V">
   <global></global>
   <function>return -12</function>
   <linked_source>/etv/voltage/data</linked_source>
   <additional_sources/>
  </snippet>
 </customMathEquations>
 <snippets/>
</root>
