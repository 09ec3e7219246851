# The identification experiment (docs/identification.md): open-loop wheel voltages that make
# every constant of the DMR model show in the wheel rates -- slow ramps forward and back,
# steps at several levels, a turn in place, opposite wheel steps, one wheel alone, a chirp.
# `arnnedvsc sim --config config/excitation.yaml --bag BAG` (or `arnnedvsc run ... --bag`)
# records it; `arnnedvsc identify BAG --out robot.yaml` fits the dmr.* constants to it.
# The safety limits: no level above excitation.max_voltage; a wheel rim faster than
# excitation.max_speed, or the end of excitation.max_duration, ends the experiment at 0 V.
# On a real robot: wheels off the ground first, and set dmr.* to your best guess (the
# identification starts from them), plant.supply_voltage / controller.voltage_limit to
# your supply and excitation.max_voltage below it.
/**:
  ros__parameters:
    sample_time: 0.0025
    seed: 0
    plant:
      model: dmr
      initial_pose: [0.0, 0.0, 1.5707963267948966]
      supply_voltage: 24.0
      encoder_counts: 4096
    controller:
      type: excitation
      voltage_limit: 24.0
    excitation:
      max_voltage: 20.0
      max_speed: 3.0
      max_duration: 60.0
      chirp: true
    sim:
      duration: 60.0
