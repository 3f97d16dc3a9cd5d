<?xml version='1.0' encoding='UTF-8'?>
<!-- PlotJuggler layout for a damp-by-wire bag (File > Load data: the bag, then
     File > Load layout: this file). Series are named as PlotJuggler names ROS 2 fields:
     /topic/field. Topics are the graph's in the root namespace (a run in the namespace
     /car1 records /car1/car_state etc., which this layout does not name).
     tests/test_layouts.py checks every name against msgs/msg/*.msg and a recorded bag. -->
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab tab_name="Suspension" containers="1">
   <Container>
    <DockSplitter orientation="-" count="1" sizes="1">
     <DockSplitter orientation="|" count="3" sizes="0.34;0.33;0.33">
      <DockSplitter orientation="-" count="3" sizes="0.34;0.33;0.33">
       <DockArea name="sprung-mass acceleration [m/s^2]">
        <plot style="Lines" flip_x="false" flip_y="false" mode="TimeSeries">
         <limitY/>
         <curve name="/car_state/sprung_acceleration_m_s2" color="#1f77b4"/>
        </plot>
       </DockArea>
       <DockArea name="suspension and tyre deflection [m]">
        <plot style="Lines" flip_x="false" flip_y="false" mode="TimeSeries">
         <limitY/>
         <curve name="/car_state/suspension_deflection_m" color="#1f77b4"/>
         <curve name="/car_state/tyre_deflection_m" color="#d62728"/>
        </plot>
       </DockArea>
       <DockArea name="road profile z0 [m]">
        <plot style="Lines" flip_x="false" flip_y="false" mode="TimeSeries">
         <limitY/>
         <curve name="/road_profile/z0_m" color="#1ac938"/>
        </plot>
       </DockArea>
      </DockSplitter>
      <!-- The force-velocity loop: the damper's force against the velocity it strokes at
           (damper_stroke, the car's true motion; car_state is what the sensors give). An
           XY curve pairs the two series sample by sample, which PlotJuggler accepts only
           when both have the same time stamps (damper_stroke and damper_state carry one
           message per exchange step, stamped t_k). -->
      <DockArea name="damper force [N] vs relative velocity [m/s]">
       <plot style="Lines" flip_x="false" flip_y="false" mode="XYPlot">
        <limitY/>
        <curve name="force_n vs suspension_velocity_m_s" color="#9467bd" curve_x="/damper_stroke/suspension_velocity_m_s" curve_y="/damper_state/force_n"/>
       </plot>
      </DockArea>
      <DockSplitter orientation="-" count="2" sizes="0.5;0.5">
       <DockArea name="MRD coil current [A]">
        <plot style="Lines" flip_x="false" flip_y="false" mode="TimeSeries">
         <limitY/>
         <curve name="/damper_state/current_a" color="#1f77b4"/>
         <curve name="/damper_command/current_demand_a" color="#ff7f0e"/>
        </plot>
       </DockArea>
       <DockArea name="FD actuator pressure [Pa]">
        <plot style="Lines" flip_x="false" flip_y="false" mode="TimeSeries">
         <limitY/>
         <curve name="/damper_state/actuator_pressure_pa" color="#1f77b4"/>
         <curve name="/damper_command/pressure_demand_pa" color="#ff7f0e"/>
        </plot>
       </DockArea>
      </DockSplitter>
     </DockSplitter>
    </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0"/>
 </tabbed_widget>
 <use_relative_time_offset enabled="1"/>
</root>
