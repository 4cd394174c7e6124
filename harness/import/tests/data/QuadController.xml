<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="QuadController" guid="{e04463de-5d33-9b63-2f36-4e7e117b0742}" description="Two-layer MPC quadcopter controller (attitude MPC + CTC-MPC torque layer), with offset-free MPC, PID and LQR baselines" version="0.1.0" generationTool="quad-controller-fmu 0.1.0">
  <CoSimulation modelIdentifier="QuadController" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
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
    <Unit name="rad/s2">
      <BaseUnit s="-2" rad="1"/>
      <DisplayUnit name="deg/s2" factor="57.29577951308232"/>
    </Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <SimpleType name="ControllerKind" description="Which controller runs">
      <Enumeration>
        <Item name="mpc" value="1" description="two-layer MPC of the paper"/>
        <Item name="mpc_dob" value="2" description="two-layer MPC with a disturbance observer and re-targeted inputs"/>
        <Item name="pid" value="3" description="cascaded PID with reference feed-forward through the CTC"/>
        <Item name="lqr" value="4" description="discrete LQR on the two layers' linear models"/>
        <Item name="se3" value="5" description="geometric SE(3) tracking controller (Lee, Leok, McClamroch 2010)"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="TuningKind" description="Defaults of the bounds and weights">
      <Enumeration>
        <Item name="default" value="1" description="the project's tuning (docs/design.md §6b: each change from the paper, measured)"/>
        <Item name="paper" value="2" description="Tables 1-2 exactly as printed"/>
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
    <ScalarVariable name="x" valueReference="0" description="Measured position north" causality="input" variability="continuous">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <!-- 2 -->
    <ScalarVariable name="y" valueReference="1" description="Measured position east" causality="input" variability="continuous">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <!-- 3 -->
    <ScalarVariable name="z" valueReference="2" description="Measured position up" causality="input" variability="continuous">
      <Real unit="m" start="5"/>
    </ScalarVariable>
    <!-- 4 -->
    <ScalarVariable name="vx" valueReference="3" description="Measured velocity north" causality="input" variability="continuous">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <!-- 5 -->
    <ScalarVariable name="vy" valueReference="4" description="Measured velocity east" causality="input" variability="continuous">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <!-- 6 -->
    <ScalarVariable name="vz" valueReference="5" description="Measured velocity up" causality="input" variability="continuous">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <!-- 7 -->
    <ScalarVariable name="phi" valueReference="6" description="Measured roll angle" causality="input" variability="continuous">
      <Real unit="rad" displayUnit="deg" start="0"/>
    </ScalarVariable>
    <!-- 8 -->
    <ScalarVariable name="theta" valueReference="7" description="Measured pitch angle" causality="input" variability="continuous">
      <Real unit="rad" displayUnit="deg" start="0"/>
    </ScalarVariable>
    <!-- 9 -->
    <ScalarVariable name="psi" valueReference="8" description="Measured yaw angle" causality="input" variability="continuous">
      <Real unit="rad" displayUnit="deg" start="0"/>
    </ScalarVariable>
    <!-- 10 -->
    <ScalarVariable name="p" valueReference="9" description="Measured body roll rate" causality="input" variability="continuous">
      <Real unit="rad/s" displayUnit="deg/s" start="0"/>
    </ScalarVariable>
    <!-- 11 -->
    <ScalarVariable name="q" valueReference="10" description="Measured body pitch rate" causality="input" variability="continuous">
      <Real unit="rad/s" displayUnit="deg/s" start="0"/>
    </ScalarVariable>
    <!-- 12 -->
    <ScalarVariable name="r" valueReference="11" description="Measured body yaw rate" causality="input" variability="continuous">
      <Real unit="rad/s" displayUnit="deg/s" start="0"/>
    </ScalarVariable>
    <!-- 13 -->
    <ScalarVariable name="T" valueReference="12" description="Thrust command (plant input)" causality="output" variability="discrete">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 14 -->
    <ScalarVariable name="tau_phi" valueReference="13" description="Roll torque command (plant input)" causality="output" variability="discrete">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 15 -->
    <ScalarVariable name="tau_theta" valueReference="14" description="Pitch torque command (plant input)" causality="output" variability="discrete">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 16 -->
    <ScalarVariable name="tau_psi" valueReference="15" description="Yaw torque command (plant input)" causality="output" variability="discrete">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 17 -->
    <ScalarVariable name="w1_cmd" valueReference="16" description="Rotor 1 speed of the command through the mixer, clamped" causality="output" variability="discrete">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- 18 -->
    <ScalarVariable name="w2_cmd" valueReference="17" description="Rotor 2 speed of the command through the mixer, clamped" causality="output" variability="discrete">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- 19 -->
    <ScalarVariable name="w3_cmd" valueReference="18" description="Rotor 3 speed of the command through the mixer, clamped" causality="output" variability="discrete">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- 20 -->
    <ScalarVariable name="w4_cmd" valueReference="19" description="Rotor 4 speed of the command through the mixer, clamped" causality="output" variability="discrete">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- 21 -->
    <ScalarVariable name="x_ref" valueReference="20" description="Reference position north at the sample" causality="output" variability="discrete">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 22 -->
    <ScalarVariable name="y_ref" valueReference="21" description="Reference position east" causality="output" variability="discrete">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 23 -->
    <ScalarVariable name="z_ref" valueReference="22" description="Reference position up" causality="output" variability="discrete">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 24 -->
    <ScalarVariable name="vx_ref" valueReference="23" description="Reference velocity north" causality="output" variability="discrete">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- 25 -->
    <ScalarVariable name="vy_ref" valueReference="24" description="Reference velocity east" causality="output" variability="discrete">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- 26 -->
    <ScalarVariable name="vz_ref" valueReference="25" description="Reference velocity up" causality="output" variability="discrete">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- 27 -->
    <ScalarVariable name="phi_ref" valueReference="26" description="Flat roll reference (docs/design.md §4)" causality="output" variability="discrete">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- 28 -->
    <ScalarVariable name="theta_ref" valueReference="27" description="Flat pitch reference" causality="output" variability="discrete">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- 29 -->
    <ScalarVariable name="psi_ref" valueReference="28" description="Yaw reference" causality="output" variability="discrete">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- 30 -->
    <ScalarVariable name="phi_star" valueReference="29" description="First planned roll of the attitude layer (angle command of the baselines)" causality="output" variability="discrete">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- 31 -->
    <ScalarVariable name="theta_star" valueReference="30" description="First planned pitch of the attitude layer" causality="output" variability="discrete">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- 32 -->
    <ScalarVariable name="tau_prime_phi" valueReference="31" description="Applied virtual input tau', phi" causality="output" variability="discrete">
      <Real unit="rad/s2" displayUnit="deg/s2"/>
    </ScalarVariable>
    <!-- 33 -->
    <ScalarVariable name="tau_prime_theta" valueReference="32" description="Applied virtual input tau', theta" causality="output" variability="discrete">
      <Real unit="rad/s2" displayUnit="deg/s2"/>
    </ScalarVariable>
    <!-- 34 -->
    <ScalarVariable name="tau_prime_psi" valueReference="33" description="Applied virtual input tau', psi" causality="output" variability="discrete">
      <Real unit="rad/s2" displayUnit="deg/s2"/>
    </ScalarVariable>
    <!-- 35 -->
    <ScalarVariable name="att_solve_time" valueReference="34" description="Wall time of the attitude QP solve" causality="output" variability="discrete">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- 36 -->
    <ScalarVariable name="tq_solve_time" valueReference="35" description="Wall time of the torque-layer QP solves" causality="output" variability="discrete">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- 37 -->
    <ScalarVariable name="step_time" valueReference="36" description="Wall time of the whole controller tick" causality="output" variability="discrete">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- 38 -->
    <ScalarVariable name="d_hat_x" valueReference="37" description="Disturbance-acceleration estimate (mpc_dob), x" causality="output" variability="discrete">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <!-- 39 -->
    <ScalarVariable name="d_hat_y" valueReference="38" description="Disturbance-acceleration estimate (mpc_dob), y" causality="output" variability="discrete">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <!-- 40 -->
    <ScalarVariable name="d_hat_z" valueReference="39" description="Disturbance-acceleration estimate (mpc_dob), z" causality="output" variability="discrete">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <!-- 41 -->
    <ScalarVariable name="att_iterations" valueReference="0" description="Iterations of the attitude solve" causality="output" variability="discrete">
      <Integer/>
    </ScalarVariable>
    <!-- 42 -->
    <ScalarVariable name="tq_iterations" valueReference="1" description="Iterations of the torque-layer solves (sum over axes)" causality="output" variability="discrete">
      <Integer/>
    </ScalarVariable>
    <!-- 43 -->
    <ScalarVariable name="att_status" valueReference="2" description="Attitude solve: -1 n/a, 0 solved, 1 almost solved, 2 failed (shifted plan used)" causality="output" variability="discrete">
      <Integer/>
    </ScalarVariable>
    <!-- 44 -->
    <ScalarVariable name="tq_status" valueReference="3" description="Torque-layer solve: -1 n/a, 0 solved, 1 almost solved, 2 failed (shifted plan used)" causality="output" variability="discrete">
      <Integer/>
    </ScalarVariable>
    <!-- 45 -->
    <ScalarVariable name="controller" valueReference="4" description="Which controller runs" causality="parameter" variability="fixed">
      <Enumeration declaredType="ControllerKind" start="1"/>
    </ScalarVariable>
    <!-- 46 -->
    <ScalarVariable name="tuning" valueReference="5" description="Defaults of every bound and weight below" causality="parameter" variability="fixed">
      <Enumeration declaredType="TuningKind" start="1"/>
    </ScalarVariable>
    <!-- 47 -->
    <ScalarVariable name="att_Np" valueReference="6" description="Attitude layer horizon (Table 2)" causality="parameter" variability="fixed">
      <Integer min="1" max="100" start="20"/>
    </ScalarVariable>
    <!-- 48 -->
    <ScalarVariable name="tq_Np" valueReference="7" description="Torque layer horizon (Table 2)" causality="parameter" variability="fixed">
      <Integer min="1" max="100" start="8"/>
    </ScalarVariable>
    <!-- 49 -->
    <ScalarVariable name="n_ctrl" valueReference="8" description="B-spline control points per axis of the reference" causality="parameter" variability="fixed">
      <Integer min="1" max="400" start="26"/>
    </ScalarVariable>
    <!-- 50 -->
    <ScalarVariable name="sample_period" valueReference="40" description="Controller sample period; a communication step must be an integer multiple" causality="parameter" variability="fixed">
      <Real unit="s" min="0.001" max="1" start="0.01"/>
    </ScalarVariable>
    <!-- 51 -->
    <ScalarVariable name="att_angle_max" valueReference="41" description="Attitude layer: |phi|, |theta| bound (Table 1)" causality="parameter" variability="fixed">
      <Real unit="rad" displayUnit="deg" min="1e-6" max="1.5707963267948966" start="0.08726646259971647"/>
    </ScalarVariable>
    <!-- 52 -->
    <ScalarVariable name="att_dangle_max" valueReference="42" description="Attitude layer: per-step change of phi, theta (Table 1)" causality="parameter" variability="fixed">
      <Real unit="rad" displayUnit="deg" min="1e-9" max="3.141592653589793" start="0.0017453292519943296"/>
    </ScalarVariable>
    <!-- 53 -->
    <ScalarVariable name="T_min" valueReference="43" description="Attitude layer: thrust lower bound (Table 1)" causality="parameter" variability="fixed">
      <Real unit="N" min="0" max="10000" start="4.5"/>
    </ScalarVariable>
    <!-- 54 -->
    <ScalarVariable name="T_max" valueReference="44" description="Attitude layer: thrust upper bound (Table 1)" causality="parameter" variability="fixed">
      <Real unit="N" min="1e-6" max="10000" start="5.5"/>
    </ScalarVariable>
    <!-- 55 -->
    <ScalarVariable name="dT_max" valueReference="45" description="Attitude layer: per-step change of the thrust (Table 1)" causality="parameter" variability="fixed">
      <Real unit="N" min="1e-9" max="10000" start="0.003"/>
    </ScalarVariable>
    <!-- 56 -->
    <ScalarVariable name="tq_angle_max" valueReference="46" description="Torque layer: |phi|, |theta| bound, soft (Table 1)" causality="parameter" variability="fixed">
      <Real unit="rad" displayUnit="deg" min="1e-6" max="1.5707963267948966" start="0.17453292519943295"/>
    </ScalarVariable>
    <!-- 57 -->
    <ScalarVariable name="tq_dangle_max" valueReference="47" description="Torque layer: per-step change of phi, theta, soft (Table 1)" causality="parameter" variability="fixed">
      <Real unit="rad" displayUnit="deg" min="1e-9" max="3.141592653589793" start="0.002617993877991494"/>
    </ScalarVariable>
    <!-- 58 -->
    <ScalarVariable name="tq_dpsi_max" valueReference="48" description="Torque layer: per-step change of psi, soft (Table 1)" causality="parameter" variability="fixed">
      <Real unit="rad" displayUnit="deg" min="1e-9" max="3.141592653589793" start="0.0017453292519943296"/>
    </ScalarVariable>
    <!-- 59 -->
    <ScalarVariable name="taup_max" valueReference="49" description="Torque layer: |tau'| bound (Table 1)" causality="parameter" variability="fixed">
      <Real unit="rad/s2" displayUnit="deg/s2" min="1e-9" max="1000000" start="0.29670597283903605"/>
    </ScalarVariable>
    <!-- 60 -->
    <ScalarVariable name="dtaup_max" valueReference="50" description="Torque layer: per-step change of tau' (Table 1)" causality="parameter" variability="fixed">
      <Real unit="rad/s2" displayUnit="deg/s2" min="1e-9" max="1000000" start="0.17453292519943295"/>
    </ScalarVariable>
    <!-- 61 -->
    <ScalarVariable name="slack_weight" valueReference="51" description="L1 penalty on the slack of the soft angle constraints" causality="parameter" variability="fixed">
      <Real min="1e-9" max="1000000000000" start="10000"/>
    </ScalarVariable>
    <!-- 62 -->
    <ScalarVariable name="join_start" valueReference="52" description="1: track a joining reference from a start off the reference, 0: none (docs/design.md §4.6)" causality="parameter" variability="fixed">
      <Real min="0" max="1" start="1"/>
    </ScalarVariable>
    <!-- 63 -->
    <ScalarVariable name="join_share" valueReference="53" description="Fraction of each limit the join's correction takes in its first length (docs/design.md §4.6)" causality="parameter" variability="fixed">
      <Real min="0" max="1" start="0.5"/>
    </ScalarVariable>
    <!-- 64 -->
    <ScalarVariable name="replan_err" valueReference="54" description="Re-plan a join in flight past this position error to the tracked reference; 0: never (docs/design.md §4.6)" causality="parameter" variability="fixed">
      <Real unit="m" min="0" max="1000" start="0.15"/>
    </ScalarVariable>
    <!-- 65 -->
    <ScalarVariable name="replan_rearm" valueReference="55" description="After an in-flight re-plan, the error must come back below this before the next (hysteresis)" causality="parameter" variability="fixed">
      <Real unit="m" min="0" max="1000" start="0.05"/>
    </ScalarVariable>
    <!-- 66 -->
    <ScalarVariable name="replan_cooldown" valueReference="56" description="Shortest time between two in-flight re-plans" causality="parameter" variability="fixed">
      <Real unit="s" min="0" max="10000" start="2"/>
    </ScalarVariable>
    <!-- 67 -->
    <ScalarVariable name="att_Qx_1" valueReference="57" description="Attitude layer state weight (Table 2), x" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="150"/>
    </ScalarVariable>
    <!-- 68 -->
    <ScalarVariable name="att_Qx_2" valueReference="58" description="Attitude layer state weight (Table 2), y" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="150"/>
    </ScalarVariable>
    <!-- 69 -->
    <ScalarVariable name="att_Qx_3" valueReference="59" description="Attitude layer state weight (Table 2), z" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="150"/>
    </ScalarVariable>
    <!-- 70 -->
    <ScalarVariable name="att_Qx_4" valueReference="60" description="Attitude layer state weight (Table 2), vx" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="1"/>
    </ScalarVariable>
    <!-- 71 -->
    <ScalarVariable name="att_Qx_5" valueReference="61" description="Attitude layer state weight (Table 2), vy" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="1"/>
    </ScalarVariable>
    <!-- 72 -->
    <ScalarVariable name="att_Qx_6" valueReference="62" description="Attitude layer state weight (Table 2), vz" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="1"/>
    </ScalarVariable>
    <!-- 73 -->
    <ScalarVariable name="att_Qu_1" valueReference="63" description="Attitude layer input weight (Table 2), T" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="1"/>
    </ScalarVariable>
    <!-- 74 -->
    <ScalarVariable name="att_Qu_2" valueReference="64" description="Attitude layer input weight (Table 2), phi" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="5"/>
    </ScalarVariable>
    <!-- 75 -->
    <ScalarVariable name="att_Qu_3" valueReference="65" description="Attitude layer input weight (Table 2), theta" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="5"/>
    </ScalarVariable>
    <!-- 76 -->
    <ScalarVariable name="att_Qdu_1" valueReference="66" description="Attitude layer input-rate weight (Table 2), T" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="0.01"/>
    </ScalarVariable>
    <!-- 77 -->
    <ScalarVariable name="att_Qdu_2" valueReference="67" description="Attitude layer input-rate weight (Table 2), phi" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="0.01"/>
    </ScalarVariable>
    <!-- 78 -->
    <ScalarVariable name="att_Qdu_3" valueReference="68" description="Attitude layer input-rate weight (Table 2), theta" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="0.01"/>
    </ScalarVariable>
    <!-- 79 -->
    <ScalarVariable name="att_Qtx_1" valueReference="69" description="Attitude layer terminal weight (Table 2), x" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="150"/>
    </ScalarVariable>
    <!-- 80 -->
    <ScalarVariable name="att_Qtx_2" valueReference="70" description="Attitude layer terminal weight (Table 2), y" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="150"/>
    </ScalarVariable>
    <!-- 81 -->
    <ScalarVariable name="att_Qtx_3" valueReference="71" description="Attitude layer terminal weight (Table 2), z" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="200"/>
    </ScalarVariable>
    <!-- 82 -->
    <ScalarVariable name="att_Qtx_4" valueReference="72" description="Attitude layer terminal weight (Table 2), vx" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="200"/>
    </ScalarVariable>
    <!-- 83 -->
    <ScalarVariable name="att_Qtx_5" valueReference="73" description="Attitude layer terminal weight (Table 2), vy" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="200"/>
    </ScalarVariable>
    <!-- 84 -->
    <ScalarVariable name="att_Qtx_6" valueReference="74" description="Attitude layer terminal weight (Table 2), vz" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="200"/>
    </ScalarVariable>
    <!-- 85 -->
    <ScalarVariable name="tq_Qx_1" valueReference="75" description="Torque layer state weight (Table 2), phi" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="1000"/>
    </ScalarVariable>
    <!-- 86 -->
    <ScalarVariable name="tq_Qx_2" valueReference="76" description="Torque layer state weight (Table 2), theta" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="1000"/>
    </ScalarVariable>
    <!-- 87 -->
    <ScalarVariable name="tq_Qx_3" valueReference="77" description="Torque layer state weight (Table 2), psi" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="1000"/>
    </ScalarVariable>
    <!-- 88 -->
    <ScalarVariable name="tq_Qx_4" valueReference="78" description="Torque layer state weight (Table 2), phi_dot" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="1"/>
    </ScalarVariable>
    <!-- 89 -->
    <ScalarVariable name="tq_Qx_5" valueReference="79" description="Torque layer state weight (Table 2), theta_dot" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="1"/>
    </ScalarVariable>
    <!-- 90 -->
    <ScalarVariable name="tq_Qx_6" valueReference="80" description="Torque layer state weight (Table 2), psi_dot" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="1"/>
    </ScalarVariable>
    <!-- 91 -->
    <ScalarVariable name="tq_Qu_1" valueReference="81" description="Torque layer input weight (Table 2), tau'_phi" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="0.015"/>
    </ScalarVariable>
    <!-- 92 -->
    <ScalarVariable name="tq_Qu_2" valueReference="82" description="Torque layer input weight (Table 2), tau'_theta" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="0.015"/>
    </ScalarVariable>
    <!-- 93 -->
    <ScalarVariable name="tq_Qu_3" valueReference="83" description="Torque layer input weight (Table 2), tau'_psi" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="0.01"/>
    </ScalarVariable>
    <!-- 94 -->
    <ScalarVariable name="tq_Qdu_1" valueReference="84" description="Torque layer input-rate weight (Table 2), tau'_phi" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="0"/>
    </ScalarVariable>
    <!-- 95 -->
    <ScalarVariable name="tq_Qdu_2" valueReference="85" description="Torque layer input-rate weight (Table 2), tau'_theta" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="0"/>
    </ScalarVariable>
    <!-- 96 -->
    <ScalarVariable name="tq_Qdu_3" valueReference="86" description="Torque layer input-rate weight (Table 2), tau'_psi" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="0"/>
    </ScalarVariable>
    <!-- 97 -->
    <ScalarVariable name="tq_Qtx_1" valueReference="87" description="Torque layer terminal weight (Table 2), phi" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="100"/>
    </ScalarVariable>
    <!-- 98 -->
    <ScalarVariable name="tq_Qtx_2" valueReference="88" description="Torque layer terminal weight (Table 2), theta" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="100"/>
    </ScalarVariable>
    <!-- 99 -->
    <ScalarVariable name="tq_Qtx_3" valueReference="89" description="Torque layer terminal weight (Table 2), psi" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="100"/>
    </ScalarVariable>
    <!-- 100 -->
    <ScalarVariable name="tq_Qtx_4" valueReference="90" description="Torque layer terminal weight (Table 2), phi_dot" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="100"/>
    </ScalarVariable>
    <!-- 101 -->
    <ScalarVariable name="tq_Qtx_5" valueReference="91" description="Torque layer terminal weight (Table 2), theta_dot" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="100"/>
    </ScalarVariable>
    <!-- 102 -->
    <ScalarVariable name="tq_Qtx_6" valueReference="92" description="Torque layer terminal weight (Table 2), psi_dot" causality="parameter" variability="fixed">
      <Real min="0" max="1000000000000" start="100"/>
    </ScalarVariable>
    <!-- 103 -->
    <ScalarVariable name="model_m" valueReference="93" description="Controller model: mass" causality="parameter" variability="fixed">
      <Real unit="kg" min="0.001" max="1000" start="0.5"/>
    </ScalarVariable>
    <!-- 104 -->
    <ScalarVariable name="model_g" valueReference="94" description="Controller model: gravity" causality="parameter" variability="fixed">
      <Real unit="m/s2" min="0.001" max="100" start="9.81"/>
    </ScalarVariable>
    <!-- 105 -->
    <ScalarVariable name="model_KT" valueReference="95" description="Controller model: rotor thrust coefficient, f = KT w^2" causality="parameter" variability="fixed">
      <Real unit="N.s2" min="1e-12" max="1" start="2.98e-6"/>
    </ScalarVariable>
    <!-- 106 -->
    <ScalarVariable name="model_b" valueReference="96" description="Controller model: rotor drag-torque coefficient" causality="parameter" variability="fixed">
      <Real unit="N.m.s2" min="1e-15" max="1" start="1.14e-7"/>
    </ScalarVariable>
    <!-- 107 -->
    <ScalarVariable name="model_L" valueReference="97" description="Controller model: arm length" causality="parameter" variability="fixed">
      <Real unit="m" min="0.001" max="100" start="0.225"/>
    </ScalarVariable>
    <!-- 108 -->
    <ScalarVariable name="model_Ixx" valueReference="98" description="Controller model: roll inertia" causality="parameter" variability="fixed">
      <Real unit="kg.m2" min="1e-9" max="1000" start="0.004856"/>
    </ScalarVariable>
    <!-- 109 -->
    <ScalarVariable name="model_Iyy" valueReference="99" description="Controller model: pitch inertia" causality="parameter" variability="fixed">
      <Real unit="kg.m2" min="1e-9" max="1000" start="0.004856"/>
    </ScalarVariable>
    <!-- 110 -->
    <ScalarVariable name="model_Izz" valueReference="100" description="Controller model: yaw inertia" causality="parameter" variability="fixed">
      <Real unit="kg.m2" min="1e-9" max="1000" start="0.008801"/>
    </ScalarVariable>
    <!-- 111 -->
    <ScalarVariable name="model_C_D" valueReference="101" description="Controller model: drag coefficient (0: no drag)" causality="parameter" variability="fixed">
      <Real min="0" max="100" start="0.8"/>
    </ScalarVariable>
    <!-- 112 -->
    <ScalarVariable name="model_rho" valueReference="102" description="Controller model: air density" causality="parameter" variability="fixed">
      <Real unit="kg/m3" min="0" max="100" start="1.225"/>
    </ScalarVariable>
    <!-- 113 -->
    <ScalarVariable name="model_Ax" valueReference="103" description="Controller model: drag reference area, north" causality="parameter" variability="fixed">
      <Real unit="m2" min="0" max="1000" start="0.01425"/>
    </ScalarVariable>
    <!-- 114 -->
    <ScalarVariable name="model_Ay" valueReference="104" description="Controller model: drag reference area, east" causality="parameter" variability="fixed">
      <Real unit="m2" min="0" max="1000" start="0.01425"/>
    </ScalarVariable>
    <!-- 115 -->
    <ScalarVariable name="model_Az" valueReference="105" description="Controller model: drag reference area, up" causality="parameter" variability="fixed">
      <Real unit="m2" min="0" max="1000" start="0.091"/>
    </ScalarVariable>
    <!-- 116 -->
    <ScalarVariable name="model_w_max" valueReference="106" description="Controller model: hard rotor-speed limit" causality="parameter" variability="fixed">
      <Real unit="rad/s" min="1" max="1000000" start="1000"/>
    </ScalarVariable>
    <!-- 117 -->
    <ScalarVariable name="n_waypoints" valueReference="9" description="Number of waypoints used (wp1 .. wpN)" causality="parameter" variability="fixed">
      <Integer min="2" max="10" start="5"/>
    </ScalarVariable>
    <!-- 118 -->
    <ScalarVariable name="wp1_x" valueReference="107" description="Waypoint 1, north" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <!-- 119 -->
    <ScalarVariable name="wp1_y" valueReference="108" description="Waypoint 1, east" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <!-- 120 -->
    <ScalarVariable name="wp1_z" valueReference="109" description="Waypoint 1, up" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="5"/>
    </ScalarVariable>
    <!-- 121 -->
    <ScalarVariable name="wp1_t" valueReference="110" description="Waypoint 1, time" causality="parameter" variability="fixed">
      <Real unit="s" min="-10000" max="10000" start="0"/>
    </ScalarVariable>
    <!-- 122 -->
    <ScalarVariable name="wp2_x" valueReference="111" description="Waypoint 2, north" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="0.4"/>
    </ScalarVariable>
    <!-- 123 -->
    <ScalarVariable name="wp2_y" valueReference="112" description="Waypoint 2, east" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="0.9"/>
    </ScalarVariable>
    <!-- 124 -->
    <ScalarVariable name="wp2_z" valueReference="113" description="Waypoint 2, up" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="6"/>
    </ScalarVariable>
    <!-- 125 -->
    <ScalarVariable name="wp2_t" valueReference="114" description="Waypoint 2, time" causality="parameter" variability="fixed">
      <Real unit="s" min="-10000" max="10000" start="3"/>
    </ScalarVariable>
    <!-- 126 -->
    <ScalarVariable name="wp3_x" valueReference="115" description="Waypoint 3, north" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="1.4"/>
    </ScalarVariable>
    <!-- 127 -->
    <ScalarVariable name="wp3_y" valueReference="116" description="Waypoint 3, east" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="1.2"/>
    </ScalarVariable>
    <!-- 128 -->
    <ScalarVariable name="wp3_z" valueReference="117" description="Waypoint 3, up" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="6.5"/>
    </ScalarVariable>
    <!-- 129 -->
    <ScalarVariable name="wp3_t" valueReference="118" description="Waypoint 3, time" causality="parameter" variability="fixed">
      <Real unit="s" min="-10000" max="10000" start="5.5"/>
    </ScalarVariable>
    <!-- 130 -->
    <ScalarVariable name="wp4_x" valueReference="119" description="Waypoint 4, north" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="2"/>
    </ScalarVariable>
    <!-- 131 -->
    <ScalarVariable name="wp4_y" valueReference="120" description="Waypoint 4, east" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="0.8"/>
    </ScalarVariable>
    <!-- 132 -->
    <ScalarVariable name="wp4_z" valueReference="121" description="Waypoint 4, up" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="5.7"/>
    </ScalarVariable>
    <!-- 133 -->
    <ScalarVariable name="wp4_t" valueReference="122" description="Waypoint 4, time" causality="parameter" variability="fixed">
      <Real unit="s" min="-10000" max="10000" start="7"/>
    </ScalarVariable>
    <!-- 134 -->
    <ScalarVariable name="wp5_x" valueReference="123" description="Waypoint 5, north" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="1.5"/>
    </ScalarVariable>
    <!-- 135 -->
    <ScalarVariable name="wp5_y" valueReference="124" description="Waypoint 5, east" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="-0.5"/>
    </ScalarVariable>
    <!-- 136 -->
    <ScalarVariable name="wp5_z" valueReference="125" description="Waypoint 5, up" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="5"/>
    </ScalarVariable>
    <!-- 137 -->
    <ScalarVariable name="wp5_t" valueReference="126" description="Waypoint 5, time" causality="parameter" variability="fixed">
      <Real unit="s" min="-10000" max="10000" start="10"/>
    </ScalarVariable>
    <!-- 138 -->
    <ScalarVariable name="wp6_x" valueReference="127" description="Waypoint 6, north" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <!-- 139 -->
    <ScalarVariable name="wp6_y" valueReference="128" description="Waypoint 6, east" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <!-- 140 -->
    <ScalarVariable name="wp6_z" valueReference="129" description="Waypoint 6, up" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <!-- 141 -->
    <ScalarVariable name="wp6_t" valueReference="130" description="Waypoint 6, time" causality="parameter" variability="fixed">
      <Real unit="s" min="-10000" max="10000" start="0"/>
    </ScalarVariable>
    <!-- 142 -->
    <ScalarVariable name="wp7_x" valueReference="131" description="Waypoint 7, north" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <!-- 143 -->
    <ScalarVariable name="wp7_y" valueReference="132" description="Waypoint 7, east" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <!-- 144 -->
    <ScalarVariable name="wp7_z" valueReference="133" description="Waypoint 7, up" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <!-- 145 -->
    <ScalarVariable name="wp7_t" valueReference="134" description="Waypoint 7, time" causality="parameter" variability="fixed">
      <Real unit="s" min="-10000" max="10000" start="0"/>
    </ScalarVariable>
    <!-- 146 -->
    <ScalarVariable name="wp8_x" valueReference="135" description="Waypoint 8, north" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <!-- 147 -->
    <ScalarVariable name="wp8_y" valueReference="136" description="Waypoint 8, east" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <!-- 148 -->
    <ScalarVariable name="wp8_z" valueReference="137" description="Waypoint 8, up" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <!-- 149 -->
    <ScalarVariable name="wp8_t" valueReference="138" description="Waypoint 8, time" causality="parameter" variability="fixed">
      <Real unit="s" min="-10000" max="10000" start="0"/>
    </ScalarVariable>
    <!-- 150 -->
    <ScalarVariable name="wp9_x" valueReference="139" description="Waypoint 9, north" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <!-- 151 -->
    <ScalarVariable name="wp9_y" valueReference="140" description="Waypoint 9, east" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <!-- 152 -->
    <ScalarVariable name="wp9_z" valueReference="141" description="Waypoint 9, up" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <!-- 153 -->
    <ScalarVariable name="wp9_t" valueReference="142" description="Waypoint 9, time" causality="parameter" variability="fixed">
      <Real unit="s" min="-10000" max="10000" start="0"/>
    </ScalarVariable>
    <!-- 154 -->
    <ScalarVariable name="wp10_x" valueReference="143" description="Waypoint 10, north" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <!-- 155 -->
    <ScalarVariable name="wp10_y" valueReference="144" description="Waypoint 10, east" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <!-- 156 -->
    <ScalarVariable name="wp10_z" valueReference="145" description="Waypoint 10, up" causality="parameter" variability="fixed">
      <Real unit="m" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <!-- 157 -->
    <ScalarVariable name="wp10_t" valueReference="146" description="Waypoint 10, time" causality="parameter" variability="fixed">
      <Real unit="s" min="-10000" max="10000" start="0"/>
    </ScalarVariable>
    <!-- 158 -->
    <ScalarVariable name="input_delay" valueReference="10" description="Samples between computing a command and the plant applying it, compensated by predicting the state through the controller's model: 0 for a Gauss-Seidel master that steps the controller first, 1 for a Jacobi master" causality="parameter" variability="fixed">
      <Integer min="0" max="4" start="0"/>
    </ScalarVariable>
    <!-- 159 -->
    <ScalarVariable name="spline_degree" valueReference="11" description="Degree of the reference B-spline (&gt;= 5: the reference is at rest up to snap)" causality="parameter" variability="fixed">
      <Integer min="5" max="9" start="5"/>
    </ScalarVariable>
    <!-- 160 -->
    <ScalarVariable name="psi_ref_const" valueReference="147" description="Constant yaw reference" causality="parameter" variability="fixed">
      <Real unit="rad" displayUnit="deg" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <!-- 161 -->
    <ScalarVariable name="T_prev0" valueReference="148" description="Thrust applied before the start: the hover that holds the vehicle at rest (default: m g of the default plant). Set it to the plant's m g when the plant's mass differs; the controller's model_m need not know it" causality="parameter" variability="fixed">
      <Real unit="N" min="1e-6" max="10000" start="4.905"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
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
      <Unknown index="31"/>
      <Unknown index="32"/>
      <Unknown index="33"/>
      <Unknown index="34"/>
      <Unknown index="35"/>
      <Unknown index="36"/>
      <Unknown index="37"/>
      <Unknown index="38"/>
      <Unknown index="39"/>
      <Unknown index="40"/>
      <Unknown index="41"/>
      <Unknown index="42"/>
      <Unknown index="43"/>
      <Unknown index="44"/>
    </Outputs>
    <InitialUnknowns>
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
      <Unknown index="31"/>
      <Unknown index="32"/>
      <Unknown index="33"/>
      <Unknown index="34"/>
      <Unknown index="35"/>
      <Unknown index="36"/>
      <Unknown index="37"/>
      <Unknown index="38"/>
      <Unknown index="39"/>
      <Unknown index="40"/>
      <Unknown index="41"/>
      <Unknown index="42"/>
      <Unknown index="43"/>
      <Unknown index="44"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
