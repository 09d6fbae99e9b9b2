<?xml version="1.0"?>
<!-- Thrust is the engine's output, no propeller dynamics (small propellers with realistic inertia
     make JSBSim's trim fail: JSBSim issue #191). -->
<direct name="direct"/>
