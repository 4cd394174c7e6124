<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Quadcopter" guid="{554a1880-0cc7-b585-7c82-0643d5816eba}" description="Quadcopter truth model: 6-DOF rigid body, plus-configuration rotors with a speed clamp, quadratic drag, wind (docs/design.md §2-3)" version="0.1.0" generationTool="quad-plant-fmu 0.1.0">
  <CoSimulation modelIdentifier="Quadcopter" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="m">
      <BaseUnit m="1"/>
      <DisplayUnit name="mm" factor="1000"/>
      <DisplayUnit name="km" factor="0.001"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
      <DisplayUnit name="ms" factor="1000"/>
    </Unit>
    <Unit name="kg">
      <BaseUnit kg="1"/>
      <DisplayUnit name="g" factor="1000"/>
    </Unit>
    <Unit name="m2">
      <BaseUnit m="2"/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
      <DisplayUnit name="km/h" factor="3.6"/>
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2"/>
    </Unit>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="N.s2">
      <BaseUnit kg="1" m="1"/>
    </Unit>
    <Unit name="N.m.s2">
      <BaseUnit kg="1" m="2"/>
    </Unit>
    <Unit name="kg.m2">
      <BaseUnit kg="1" m="2"/>
    </Unit>
    <Unit name="kg/m3">
      <BaseUnit kg="1" m="-3"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
      <DisplayUnit name="deg" factor="57.29577951308232"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
      <DisplayUnit name="deg/s" factor="57.29577951308232"/>
      <DisplayUnit name="rpm" factor="9.549296585513721"/>
    </Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <SimpleType name="WindModelKind" description="Wind profile of the plant">
      <Enumeration>
        <Item name="none" value="1" description="no wind"/>
        <Item name="constant" value="2" description="constant wind wind_vmax along wind_dir"/>
        <Item name="gust" value="3" description="1-cos gust: Vmax/2 (1 - cos(2 pi (t - t0)/d)) on [t0, t0 + d] along wind_dir (docs/design.md §3)"/>
        <Item name="dryden" value="4" description="Dryden turbulence (MIL-F-8785C), seeded, sigma = wind_intensity (vertical: half)"/>
      </Enumeration>
    </SimpleType>
  </TypeDefinitions>
  <LogCategories>
    <Category name="logStatusWarning" description="Messages with status fmi2Warning (always logged)"/>
    <Category name="logStatusDiscard" description="Messages with status fmi2Discard (always logged)"/>
    <Category name="logStatusError" description="Messages with status fmi2Error (always logged)"/>
    <Category name="logStatusFatal" description="Messages with status fmi2Fatal (always logged)"/>
    <Category name="logInfo" description="What the model runs (status fmi2OK), logged once at fmi2ExitInitializationMode"/>
    <Category name="logFmiCalls" description="Trace of the fmi2 calls that change the instance, with their arguments"/>
    <Category name="logAll" description="Enables every debug category"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.01"/>
  <ModelVariables>
    <!-- 1 -->
    <ScalarVariable name="T" valueReference="0" description="Thrust command" causality="input" variability="continuous">
      <Real unit="N" start="4.905"/>
    </ScalarVariable>
    <!-- 2 -->
    <ScalarVariable name="tau_phi" valueReference="1" description="Roll torque command" causality="input" variability="continuous">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <!-- 3 -->
    <ScalarVariable name="tau_theta" valueReference="2" description="Pitch torque command" causality="input" variability="continuous">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <!-- 4 -->
    <ScalarVariable name="tau_psi" valueReference="3" description="Yaw torque command" causality="input" variability="continuous">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <!-- 5 -->
    <ScalarVariable name="wind_x" valueReference="4" description="Wind added to the internal profile, north" causality="input" variability="continuous">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <!-- 6 -->
    <ScalarVariable name="wind_y" valueReference="5" description="Wind added to the internal profile, east" causality="input" variability="continuous">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <!-- 7 -->
    <ScalarVariable name="wind_z" valueReference="6" description="Wind added to the internal profile, up" causality="input" variability="continuous">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <!-- 8 -->
    <ScalarVariable name="x" valueReference="7" description="Position north" causality="output" variability="continuous">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 9 -->
    <ScalarVariable name="y" valueReference="8" description="Position east" causality="output" variability="continuous">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 10 -->
    <ScalarVariable name="z" valueReference="9" description="Position up" causality="output" variability="continuous">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 11 -->
    <ScalarVariable name="vx" valueReference="10" description="Velocity north" causality="output" variability="continuous">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- 12 -->
    <ScalarVariable name="vy" valueReference="11" description="Velocity east" causality="output" variability="continuous">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- 13 -->
    <ScalarVariable name="vz" valueReference="12" description="Velocity up" causality="output" variability="continuous">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- 14 -->
    <ScalarVariable name="phi" valueReference="13" description="Roll angle" causality="output" variability="continuous">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- 15 -->
    <ScalarVariable name="theta" valueReference="14" description="Pitch angle" causality="output" variability="continuous">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- 16 -->
    <ScalarVariable name="psi" valueReference="15" description="Yaw angle" causality="output" variability="continuous">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- 17 -->
    <ScalarVariable name="p" valueReference="16" description="Body roll rate" causality="output" variability="continuous">
      <Real unit="rad/s" displayUnit="deg/s"/>
    </ScalarVariable>
    <!-- 18 -->
    <ScalarVariable name="q" valueReference="17" description="Body pitch rate" causality="output" variability="continuous">
      <Real unit="rad/s" displayUnit="deg/s"/>
    </ScalarVariable>
    <!-- 19 -->
    <ScalarVariable name="r" valueReference="18" description="Body yaw rate" causality="output" variability="continuous">
      <Real unit="rad/s" displayUnit="deg/s"/>
    </ScalarVariable>
    <!-- 20 -->
    <ScalarVariable name="w1" valueReference="19" description="Rotor 1 speed (body +x), after the clamp" causality="output" variability="continuous">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- 21 -->
    <ScalarVariable name="w2" valueReference="20" description="Rotor 2 speed (body +y), after the clamp" causality="output" variability="continuous">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- 22 -->
    <ScalarVariable name="w3" valueReference="21" description="Rotor 3 speed (body -x), after the clamp" causality="output" variability="continuous">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- 23 -->
    <ScalarVariable name="w4" valueReference="22" description="Rotor 4 speed (body -y), after the clamp" causality="output" variability="continuous">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- 24 -->
    <ScalarVariable name="wind_used_x" valueReference="23" description="Wind used at the step start, x" causality="output" variability="continuous">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- 25 -->
    <ScalarVariable name="wind_used_y" valueReference="24" description="Wind used at the step start, y" causality="output" variability="continuous">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- 26 -->
    <ScalarVariable name="wind_used_z" valueReference="25" description="Wind used at the step start, z" causality="output" variability="continuous">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- 27 -->
    <ScalarVariable name="T_applied" valueReference="26" description="Thrust applied after the rotor clamp" causality="output" variability="continuous">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 28 -->
    <ScalarVariable name="tau_phi_applied" valueReference="27" description="Roll torque applied after the rotor clamp" causality="output" variability="continuous">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 29 -->
    <ScalarVariable name="tau_theta_applied" valueReference="28" description="Pitch torque applied after the rotor clamp" causality="output" variability="continuous">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 30 -->
    <ScalarVariable name="tau_psi_applied" valueReference="29" description="Yaw torque applied after the rotor clamp" causality="output" variability="continuous">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 31 -->
    <ScalarVariable name="m" valueReference="30" description="Mass" causality="parameter" variability="fixed">
      <Real unit="kg" min="0.001" max="1000" start="0.5"/>
    </ScalarVariable>
    <!-- 32 -->
    <ScalarVariable name="g" valueReference="31" description="Gravity" causality="parameter" variability="fixed">
      <Real unit="m/s2" min="0.001" max="100" start="9.81"/>
    </ScalarVariable>
    <!-- 33 -->
    <ScalarVariable name="KT" valueReference="32" description="Rotor thrust coefficient, f = KT w^2" causality="parameter" variability="fixed">
      <Real unit="N.s2" min="1e-12" max="1" start="2.98e-6"/>
    </ScalarVariable>
    <!-- 34 -->
    <ScalarVariable name="b" valueReference="33" description="Rotor drag-torque coefficient" causality="parameter" variability="fixed">
      <Real unit="N.m.s2" min="1e-15" max="1" start="1.14e-7"/>
    </ScalarVariable>
    <!-- 35 -->
    <ScalarVariable name="L" valueReference="34" description="Arm length" causality="parameter" variability="fixed">
      <Real unit="m" min="0.001" max="100" start="0.225"/>
    </ScalarVariable>
    <!-- 36 -->
    <ScalarVariable name="Ixx" valueReference="35" description="Roll inertia" causality="parameter" variability="fixed">
      <Real unit="kg.m2" min="1e-9" max="1000" start="0.004856"/>
    </ScalarVariable>
    <!-- 37 -->
    <ScalarVariable name="Iyy" valueReference="36" description="Pitch inertia" causality="parameter" variability="fixed">
      <Real unit="kg.m2" min="1e-9" max="1000" start="0.004856"/>
    </ScalarVariable>
    <!-- 38 -->
    <ScalarVariable name="Izz" valueReference="37" description="Yaw inertia" causality="parameter" variability="fixed">
      <Real unit="kg.m2" min="1e-9" max="1000" start="0.008801"/>
    </ScalarVariable>
    <!-- 39 -->
    <ScalarVariable name="C_D" valueReference="38" description="Drag coefficient (0: no drag)" causality="parameter" variability="fixed">
      <Real min="0" max="100" start="0.8"/>
    </ScalarVariable>
    <!-- 40 -->
    <ScalarVariable name="rho" valueReference="39" description="Air density" causality="parameter" variability="fixed">
      <Real unit="kg/m3" min="0" max="100" start="1.225"/>
    </ScalarVariable>
    <!-- 41 -->
    <ScalarVariable name="Ax" valueReference="40" description="Drag reference area, north" causality="parameter" variability="fixed">
      <Real unit="m2" min="0" max="1000" start="0.01425"/>
    </ScalarVariable>
    <!-- 42 -->
    <ScalarVariable name="Ay" valueReference="41" description="Drag reference area, east" causality="parameter" variability="fixed">
      <Real unit="m2" min="0" max="1000" start="0.01425"/>
    </ScalarVariable>
    <!-- 43 -->
    <ScalarVariable name="Az" valueReference="42" description="Drag reference area, up" causality="parameter" variability="fixed">
      <Real unit="m2" min="0" max="1000" start="0.091"/>
    </ScalarVariable>
    <!-- 44 -->
    <ScalarVariable name="w_max" valueReference="43" description="Hard rotor-speed limit" causality="parameter" variability="fixed">
      <Real unit="rad/s" min="1" max="1000000" start="1000"/>
    </ScalarVariable>
    <!-- 45 -->
    <ScalarVariable name="x0" valueReference="44" description="Initial position north" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <!-- 46 -->
    <ScalarVariable name="y0" valueReference="45" description="Initial position east" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <!-- 47 -->
    <ScalarVariable name="z0" valueReference="46" description="Initial position up" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="5"/>
    </ScalarVariable>
    <!-- 48 -->
    <ScalarVariable name="vx0" valueReference="47" description="Initial velocity north" causality="parameter" variability="fixed">
      <Real unit="m/s" min="-1000" max="1000" start="0"/>
    </ScalarVariable>
    <!-- 49 -->
    <ScalarVariable name="vy0" valueReference="48" description="Initial velocity east" causality="parameter" variability="fixed">
      <Real unit="m/s" min="-1000" max="1000" start="0"/>
    </ScalarVariable>
    <!-- 50 -->
    <ScalarVariable name="vz0" valueReference="49" description="Initial velocity up" causality="parameter" variability="fixed">
      <Real unit="m/s" min="-1000" max="1000" start="0"/>
    </ScalarVariable>
    <!-- 51 -->
    <ScalarVariable name="phi0" valueReference="50" description="Initial roll angle" causality="parameter" variability="fixed">
      <Real unit="rad" displayUnit="deg" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <!-- 52 -->
    <ScalarVariable name="theta0" valueReference="51" description="Initial pitch angle" causality="parameter" variability="fixed">
      <Real unit="rad" displayUnit="deg" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <!-- 53 -->
    <ScalarVariable name="psi0" valueReference="52" description="Initial yaw angle" causality="parameter" variability="fixed">
      <Real unit="rad" displayUnit="deg" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <!-- 54 -->
    <ScalarVariable name="p0" valueReference="53" description="Initial body roll rate" causality="parameter" variability="fixed">
      <Real unit="rad/s" displayUnit="deg/s" min="-1000" max="1000" start="0"/>
    </ScalarVariable>
    <!-- 55 -->
    <ScalarVariable name="q0" valueReference="54" description="Initial body pitch rate" causality="parameter" variability="fixed">
      <Real unit="rad/s" displayUnit="deg/s" min="-1000" max="1000" start="0"/>
    </ScalarVariable>
    <!-- 56 -->
    <ScalarVariable name="r0" valueReference="55" description="Initial body yaw rate" causality="parameter" variability="fixed">
      <Real unit="rad/s" displayUnit="deg/s" min="-1000" max="1000" start="0"/>
    </ScalarVariable>
    <!-- 57 -->
    <ScalarVariable name="wind_model" valueReference="0" description="Internal wind profile (scenario 1: none, scenario 2: gust)" causality="parameter" variability="fixed">
      <Enumeration declaredType="WindModelKind" start="1"/>
    </ScalarVariable>
    <!-- 58 -->
    <ScalarVariable name="wind_dir_x" valueReference="56" description="Direction the air moves toward (normalised), x" causality="parameter" variability="fixed">
      <Real start="-0.7071067811865476"/>
    </ScalarVariable>
    <!-- 59 -->
    <ScalarVariable name="wind_dir_y" valueReference="57" description="Direction the air moves toward (normalised), y" causality="parameter" variability="fixed">
      <Real start="-0.7071067811865476"/>
    </ScalarVariable>
    <!-- 60 -->
    <ScalarVariable name="wind_dir_z" valueReference="58" description="Direction the air moves toward (normalised), z" causality="parameter" variability="fixed">
      <Real start="0"/>
    </ScalarVariable>
    <!-- 61 -->
    <ScalarVariable name="wind_vmax" valueReference="59" description="Gust peak / constant wind speed (default 25 km/h)" causality="parameter" variability="fixed">
      <Real unit="m/s" displayUnit="km/h" min="0" max="1000" start="6.944444444444445"/>
    </ScalarVariable>
    <!-- 62 -->
    <ScalarVariable name="wind_t0" valueReference="60" description="Gust start time" causality="parameter" variability="fixed">
      <Real unit="s" min="-1000000" max="1000000" start="1"/>
    </ScalarVariable>
    <!-- 63 -->
    <ScalarVariable name="wind_d" valueReference="61" description="Gust duration" causality="parameter" variability="fixed">
      <Real unit="s" min="1e-6" max="1000000" start="8"/>
    </ScalarVariable>
    <!-- 64 -->
    <ScalarVariable name="wind_intensity" valueReference="62" description="Dryden sigma, horizontal (vertical: half)" causality="parameter" variability="fixed">
      <Real unit="m/s" min="0" max="1000" start="1"/>
    </ScalarVariable>
    <!-- 65 -->
    <ScalarVariable name="wind_seed" valueReference="1" description="Seed of the Dryden turbulence" causality="parameter" variability="fixed">
      <Integer start="1"/>
    </ScalarVariable>
    <!-- 66 -->
    <ScalarVariable name="internal_step" valueReference="63" description="Largest RK4 step inside a communication step (1 us .. 1 ms)" causality="parameter" variability="fixed">
      <Real unit="s" min="1e-6" max="0.001" start="0.001"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
      <Unknown index="12"/>
      <Unknown index="13"/>
      <Unknown index="14"/>
      <Unknown index="15"/>
      <Unknown index="16"/>
      <Unknown index="17"/>
      <Unknown index="18"/>
      <Unknown index="19"/>
      <Unknown index="20"/>
      <Unknown index="21"/>
      <Unknown index="22"/>
      <Unknown index="23"/>
      <Unknown index="24"/>
      <Unknown index="25"/>
      <Unknown index="26"/>
      <Unknown index="27"/>
      <Unknown index="28"/>
      <Unknown index="29"/>
      <Unknown index="30"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
      <Unknown index="12"/>
      <Unknown index="13"/>
      <Unknown index="14"/>
      <Unknown index="15"/>
      <Unknown index="16"/>
      <Unknown index="17"/>
      <Unknown index="18"/>
      <Unknown index="19"/>
      <Unknown index="20"/>
      <Unknown index="21"/>
      <Unknown index="22"/>
      <Unknown index="23"/>
      <Unknown index="24"/>
      <Unknown index="25"/>
      <Unknown index="26"/>
      <Unknown index="27"/>
      <Unknown index="28"/>
      <Unknown index="29"/>
      <Unknown index="30"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
