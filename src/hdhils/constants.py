"""Regulatory constants of Kokujikan No. 281, each with its unit and clause.

Code uses these names, never the bare numbers, so that every figure can be traced to the
paragraph it comes from.
"""

# Chapter 1
MODEL_STEP_S = 0.0005  # the models' fixed step, 0.5 ms (the official Simulink models'; a frame or log interval is a whole number of it)
GRAVITY_M_S2 = 9.80665  # Ch.1 §6-4 (1)
TABLE1_SLOPE = (0.9995, 1.0005)  # Ch.1 §8 Table 1: slope of the result against the SILS reference
TABLE1_INTERCEPT_FRACTION = 0.0005  # Ch.1 §8 Table 1: intercept +-0.05 % or less of the maximum value
TABLE1_R2_MIN = 0.995  # Ch.1 §8 Table 1: determination coefficient 0.995 or more

# Chapter 2 §3: engine
ENGINE_MIN_TORQUE_POINTS = 80  # Ch.2 §3-5-2 (3): at least 80 conditions in total ...
ENGINE_MIN_TORQUE_SPEEDS = 10  # ... 10 engine revolution speeds ...
ENGINE_MIN_TORQUE_COMMANDS = 8  # ... and 8 command values from full-close to full-open
ENGINE_MIN_TABLE = (10, 10)  # Ch.2 §3-5-2 (4): 10 or more speeds x 10 or more command values
ENGINE_NO_GOVERNOR_SPEED_FACTOR = 1.05  # Ch.2 §3-5-1 (2) 1: 105 % of the maximum-power speed ...
ENGINE_NO_GOVERNOR_POWER_DROP = 0.03  # ... or the speed above it where power has dropped 3 %
ENGINE_MIN_FRICTION_SPEEDS = 6  # Ch.2 §3-6-2
FUEL_MIN_SPEEDS = 6  # Ch.2 §3-7-2 (3): at least 6 speeds ...
FUEL_MIN_TORQUES = 5  # ... at least 5 torques from about 5 % load to full load ...
FUEL_MIN_POINTS = 30  # ... at least 30 conditions, plus the minimum (idle) speed
FUEL_MIN_DURATION_S = 40.0  # Ch.2 §3-7-2 (3): accumulated for at least 40 seconds
FUEL_RESOLUTION_DECIMALS = 4  # Ch.2 §3-7-2 (3): down to a unit of 0.0001 L
FUEL_SPEED_TOLERANCE_RPM = 10.0  # Ch.2 §3-7-2 (2): within +-10 min-1 of the indicated value
FUEL_REFERENCE_TEMPERATURE_C = 15.0  # Ch.2 §3-7-2 (3): volume at 288 K (15 degC)
# "approximately 5 % load" and "full-load": how near the procedure's ends a line must reach
FUEL_LOW_LOAD_MAX_FRACTION = 0.10
FUEL_FULL_LOAD_MIN_FRACTION = 0.90

# Chapter 2 §4: electric motor
MOTOR_MIN_COMMANDS = 6  # Ch.2 §4-4-1 (1): at least 6 command levels, each for drive and regeneration
MOTOR_MIN_SPEEDS = 6  # Ch.2 §4-4-1 (2): at least 6 speeds from 0 to the maximum design speed
MOTOR_SPEED_TOLERANCE_PCT = 1.0  # Ch.2 §4-4-1 (2): +-1 % ...
MOTOR_SPEED_TOLERANCE_RPM = 10.0  # ... or +-10 min-1, whichever is larger
MOTOR_MAX_VOLTAGES = 3  # Ch.2 §4-1 (4): maximum, minimum and medium voltage

# Chapter 2 §5: battery
BATTERY_HOUR_RATES = {"nimh": (3.0,), "li-ion": (1.0, 3.0)}  # Ch.2 §5-1-1 (2): n
BATTERY_LARGE_CAPACITY_AH = 20.0  # Ch.2 §5-1-4 Table 1: the two capacity classes
BATTERY_CURRENT_FACTORS = {"small": (1 / 3, 1.0, 5.0, 10.0), "large": (1 / 3, 1.0, 2.0, 5.0)}  # x n x In
BATTERY_MAX_CURRENT_A = 200.0  # Ch.2 §5-1-4 (6): upper limit of the charging / discharging current
BATTERY_MIN_DEPTHS = 3  # Ch.2 §5-1-4 (1): depth of discharge at level 3 or more
BATTERY_VOLTAGE_READING_S = 10.0  # Ch.2 §5-1-4: voltage at the 10th second
BATTERY_CURRENT_TOLERANCE_PCT = 1.0  # Ch.2 §5-1-2 (2): ammeter accuracy, +-1 % (used to match levels)
