<?xml version="1.0"?>
<!-- Electric motor for the Aerosonde model. Beard & McLain's propulsion model (k_motor = 80)
     is a fit, not a motor; a 1.5 kW motor turning JSBSim's APC 18x8E propeller gives the
     Aerosonde's ~1.3 kW class power and a level top speed near 35 m/s. -->
<electric_engine name="aerosonde_motor">
  <power unit="WATTS"> 1500.0 </power>
</electric_engine>
