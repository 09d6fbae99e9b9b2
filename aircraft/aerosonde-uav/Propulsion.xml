<?xml version="1.0"?>
<!-- One pusher/tractor motor on the body x axis through the CG (no thrust pitching moment). -->
<propulsion>
  <engine file="electric_motor">
    <feed> 0 </feed>
    <thruster file="direct">
      <location unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
      <orient unit="DEG"> <roll> 0.0 </roll> <pitch> 0.0 </pitch> <yaw> 0.0 </yaw> </orient>
    </thruster>
  </engine>
  <tank type="FUEL" number="0">
    <location unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
    <!-- an electric engine burns nothing; JSBSim still wants a tank to feed it -->
    <capacity unit="LBS"> 0.001 </capacity>
    <contents unit="LBS"> 0.001 </contents>
  </tank>
</propulsion>
