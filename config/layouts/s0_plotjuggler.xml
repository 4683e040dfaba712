<?xml version='1.0' encoding='UTF-8'?>
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab tab_name="arm_1" containers="1">
   <Container>
    <DockSplitter orientation="-" sizes="0.333333;0.333333;0.333333" count="3">
     <DockArea name="arm_1 cylinder: position and reference (live: hydrosync run --live-streams)">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range left="0" right="1" top="1" bottom="-1"/>
       <limitY/>
       <curve name="/arm_1/plant_state/arm_1/cylinder/position" color="#1f77b4"/>
       <curve name="/leader/reference/points[0]/positions[0]" color="#ff7f0e"/>
      </plot>
     </DockArea>
     <DockArea name="arm_1: tracking error (live: hydrosync run --live-streams)">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range left="0" right="1" top="1" bottom="-1"/>
       <limitY/>
       <curve name="arm_1/error/cylinder" color="#1f77b4"/>
      </plot>
     </DockArea>
     <DockArea name="arm_1: command and applied input (live: hydrosync run --live-streams)">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range left="0" right="1" top="1" bottom="-1"/>
       <limitY/>
       <curve name="/arm_1/command/arm_1/valve/effort" color="#1f77b4"/>
       <curve name="/arm_1/plant_state/arm_1/cylinder/effort" color="#ff7f0e"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab tab_name="arm_2" containers="1">
   <Container>
    <DockSplitter orientation="-" sizes="0.333333;0.333333;0.333333" count="3">
     <DockArea name="arm_2 cylinder: position and reference (live: hydrosync run --live-streams)">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range left="0" right="1" top="1" bottom="-1"/>
       <limitY/>
       <curve name="/arm_2/plant_state/arm_2/cylinder/position" color="#1f77b4"/>
       <curve name="/leader/reference/points[0]/positions[0]" color="#ff7f0e"/>
      </plot>
     </DockArea>
     <DockArea name="arm_2: tracking error (live: hydrosync run --live-streams)">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range left="0" right="1" top="1" bottom="-1"/>
       <limitY/>
       <curve name="arm_2/error/cylinder" color="#1f77b4"/>
      </plot>
     </DockArea>
     <DockArea name="arm_2: command and applied input (live: hydrosync run --live-streams)">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range left="0" right="1" top="1" bottom="-1"/>
       <limitY/>
       <curve name="/arm_2/command/arm_2/valve/effort" color="#1f77b4"/>
       <curve name="/arm_2/plant_state/arm_2/cylinder/effort" color="#ff7f0e"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab tab_name="arm_3" containers="1">
   <Container>
    <DockSplitter orientation="-" sizes="0.333333;0.333333;0.333333" count="3">
     <DockArea name="arm_3 cylinder: position and reference (live: hydrosync run --live-streams)">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range left="0" right="1" top="1" bottom="-1"/>
       <limitY/>
       <curve name="/arm_3/plant_state/arm_3/cylinder/position" color="#1f77b4"/>
       <curve name="/leader/reference/points[0]/positions[0]" color="#ff7f0e"/>
      </plot>
     </DockArea>
     <DockArea name="arm_3: tracking error (live: hydrosync run --live-streams)">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range left="0" right="1" top="1" bottom="-1"/>
       <limitY/>
       <curve name="arm_3/error/cylinder" color="#1f77b4"/>
      </plot>
     </DockArea>
     <DockArea name="arm_3: command and applied input (live: hydrosync run --live-streams)">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range left="0" right="1" top="1" bottom="-1"/>
       <limitY/>
       <curve name="/arm_3/command/arm_3/valve/effort" color="#1f77b4"/>
       <curve name="/arm_3/plant_state/arm_3/cylinder/effort" color="#ff7f0e"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0"/>
 </tabbed_widget>
 <use_relative_time_offset enabled="0"/>
 <customMathEquations>
  <snippet name="arm_1/error/cylinder">
   <global></global>
   <function>return value - v1 - (0.0)</function>
   <linked_source>/arm_1/plant_state/arm_1/cylinder/position</linked_source>
   <additional_sources><v1>/leader/reference/points[0]/positions[0]</v1></additional_sources>
  </snippet>
  <snippet name="arm_2/error/cylinder">
   <global></global>
   <function>return value - v1 - (0.0)</function>
   <linked_source>/arm_2/plant_state/arm_2/cylinder/position</linked_source>
   <additional_sources><v1>/leader/reference/points[0]/positions[0]</v1></additional_sources>
  </snippet>
  <snippet name="arm_3/error/cylinder">
   <global></global>
   <function>return value - v1 - (0.0)</function>
   <linked_source>/arm_3/plant_state/arm_3/cylinder/position</linked_source>
   <additional_sources><v1>/leader/reference/points[0]/positions[0]</v1></additional_sources>
  </snippet>
 </customMathEquations>
 <snippets/>
</root>
