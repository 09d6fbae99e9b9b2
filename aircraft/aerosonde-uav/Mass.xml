<?xml version="1.0"?>
<!-- Beard & McLain, Aerosonde inertia: Jx 0.8244, Jy 1.135, Jz 1.759, Jxz 0.1204 kg m^2. Mass 11 kg,
     the lighter end of the published 11-13.5 kg, so that the paper's 46 deg turns at 20 m/s stay
     below stall (C_L 1.14 needed at n = 1.43). JSBSim's Ixz sign convention is the negative of the
     usual product of inertia. -->
<mass_balance>
  <ixx unit="KG*M2"> 0.8244 </ixx>
  <iyy unit="KG*M2"> 1.135 </iyy>
  <izz unit="KG*M2"> 1.759 </izz>
  <ixz unit="KG*M2"> -0.1204 </ixz>
  <emptywt unit="KG"> 11.0 </emptywt>
  <location name="CG" unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
</mass_balance>
