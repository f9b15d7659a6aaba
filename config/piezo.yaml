# Piezoelectric bimorph actuator P1/P2 (paper Section 2.2.1, Eqs. 1-6; Table 4). SI units.
# The paper does not give the actuator's layers or material; Table 4 gives its volume (21.6 mm^3)
# and mass (108 mg). Chosen: a symmetric two-layer PZT-5H bimorph, 12 mm long, 0.6 mm thick,
# width tapered 4 mm -> 2 mm (mean 3 mm), so 12 x 3 x 0.6 mm = 21.6 mm^3. At the maximum field the
# free stroke is 197 um (about +-200 um, the stroke the leg design is given).
/**:
  ros__parameters:
    piezo:
      length_m: 12.0e-3               # lP, assumed: with 3 mm mean width and 0.6 mm, Table 4's 21.6 mm^3
      root_width_m: 4.0e-3            # w0, assumed: taper w0 / wnom = 4/3 (Wood et al. 2005 optimum)
      tip_width_m: 2.0e-3             # w_lP, assumed: mean width 3 mm keeps Table 4's volume
      piezo_layer_thickness_m: 0.3e-3 # assumed: 2 x 0.3 mm = 0.6 mm in all
      shim_thickness_m: 0.0           # assumed: none (plain bimorph)
      shim_modulus_pa: 2.3e+11        # assumed: carbon-fibre composite; unused while the shim is 0
      d31_m_per_v: 2.74e-10           # PZT-5H data (Morgan): |d31| = 274 pm/V, sign in the wiring
      modulus_pa: 6.06e+10            # PZT-5H data (Morgan): E = 1 / s11E, s11E = 16.5e-12 m^2/N
      max_field_v_per_m: 2.0e+6       # 2 V/um, Wood, Steltz, Fearing, Sens. Actuators A 119 (2005)
      density_kg_per_m3: 5000.0       # Table 4: 108 mg / 21.6 mm^3 = 5 g/cm^3
