<?xml version="1.0"?>
<!-- Beard & McLain, Aerosonde: S = 0.55 m^2, b = 2.8956 m, c = 0.18994 m. Reference points at the
     structural origin: the aerodynamic reference point is the centre of gravity. -->
<metrics>
  <wingarea unit="M2"> 0.55 </wingarea>
  <wingspan unit="M"> 2.8956 </wingspan>
  <chord unit="M"> 0.18994 </chord>
  <htailarea unit="M2"> 0.0 </htailarea>
  <htailarm unit="M"> 0.0 </htailarm>
  <vtailarea unit="M2"> 0.0 </vtailarea>
  <vtailarm unit="M"> 0.0 </vtailarm>
  <location name="AERORP" unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
  <location name="EYEPOINT" unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
  <location name="VRP" unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
</metrics>
