<?xml version='1.0' encoding='UTF-8'?>
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab tab_name="arm_1" containers="1">
   <Container>
    <DockSplitter orientation="-" sizes="0.166667;0.166667;0.166667;0.166667;0.166667;0.166667" count="6">
     <DockArea name="arm_1 swing: position and reference (live: hydrosync run --live-streams)">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range left="0" right="1" top="1" bottom="-1"/>
       <limitY/>
       <curve name="/arm_1/plant_state/arm_1/swing/position" color="#1f77b4"/>
       <curve name="/leader/reference/points[0]/positions[0]" color="#ff7f0e"/>
      </plot>
     </DockArea>
     <DockArea name="arm_1 boom: position and reference (live: hydrosync run --live-streams)">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range left="0" right="1" top="1" bottom="-1"/>
       <limitY/>
       <curve name="/arm_1/plant_state/arm_1/boom/position" color="#1f77b4"/>
       <curve name="/leader/reference/points[0]/positions[1]" color="#ff7f0e"/>
      </plot>
     </DockArea>
     <DockArea name="arm_1 stick: position and reference (live: hydrosync run --live-streams)">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range left="0" right="1" top="1" bottom="-1"/>
       <limitY/>
       <curve name="/arm_1/plant_state/arm_1/stick/position" color="#1f77b4"/>
       <curve name="/leader/reference/points[0]/positions[2]" color="#ff7f0e"/>
      </plot>
     </DockArea>
     <DockArea name="arm_1: tracking error (live: hydrosync run --live-streams)">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range left="0" right="1" top="1" bottom="-1"/>
       <limitY/>
       <curve name="arm_1/error/swing" color="#1f77b4"/>
       <curve name="arm_1/error/boom" color="#ff7f0e"/>
       <curve name="arm_1/error/stick" color="#2ca02c"/>
      </plot>
     </DockArea>
     <DockArea name="arm_1: command and applied input (live: hydrosync run --live-streams)">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range left="0" right="1" top="1" bottom="-1"/>
       <limitY/>
       <curve name="/arm_1/command/arm_1/valve/swing/effort" color="#1f77b4"/>
       <curve name="/arm_1/command/arm_1/valve/boom/effort" color="#ff7f0e"/>
       <curve name="/arm_1/command/arm_1/valve/stick/effort" color="#2ca02c"/>
       <curve name="/arm_1/plant_state/arm_1/swing/effort" color="#d62728"/>
       <curve name="/arm_1/plant_state/arm_1/boom/effort" color="#9467bd"/>
       <curve name="/arm_1/plant_state/arm_1/stick/effort" color="#8c564b"/>
      </plot>
     </DockArea>
     <DockArea name="arm_1: chamber pressures [Pa] (live: hydrosync run --live-streams)">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range left="0" right="1" top="1" bottom="-1"/>
       <limitY/>
       <curve name="/arm_1/plant_internals/p1/swing/position" color="#1f77b4"/>
       <curve name="/arm_1/plant_internals/p1/boom/position" color="#ff7f0e"/>
       <curve name="/arm_1/plant_internals/p1/stick/position" color="#2ca02c"/>
       <curve name="/arm_1/plant_internals/p2/swing/position" color="#d62728"/>
       <curve name="/arm_1/plant_internals/p2/boom/position" color="#9467bd"/>
       <curve name="/arm_1/plant_internals/p2/stick/position" color="#8c564b"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0"/>
 </tabbed_widget>
 <use_relative_time_offset enabled="0"/>
 <customMathEquations>
  <snippet name="arm_1/error/swing">
   <global></global>
   <function>return value - v1 - (0.0)</function>
   <linked_source>/arm_1/plant_state/arm_1/swing/position</linked_source>
   <additional_sources><v1>/leader/reference/points[0]/positions[0]</v1></additional_sources>
  </snippet>
  <snippet name="arm_1/error/boom">
   <global></global>
   <function>return value - v1 - (0.0)</function>
   <linked_source>/arm_1/plant_state/arm_1/boom/position</linked_source>
   <additional_sources><v1>/leader/reference/points[0]/positions[1]</v1></additional_sources>
  </snippet>
  <snippet name="arm_1/error/stick">
   <global></global>
   <function>return value - v1 - (0.0)</function>
   <linked_source>/arm_1/plant_state/arm_1/stick/position</linked_source>
   <additional_sources><v1>/leader/reference/points[0]/positions[2]</v1></additional_sources>
  </snippet>
 </customMathEquations>
 <snippets/>
</root>
