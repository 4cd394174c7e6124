<?xml version="1.0" encoding="UTF-8"?>
<!-- Modelled on the Modelica Association Reference FMU "BouncingBall" (FMI 2.0), with vendor
     additions a real tool writes: annotations, unknown attributes and unknown elements. -->
<fmiModelDescription
  xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
  xsi:noNamespaceSchemaLocation="fmi2ModelDescription.xsd"
  fmiVersion="2.0"
  modelName="BouncingBall"
  description="This model calculates the trajectory, over time, of a ball dropped from a height of 1 m."
  author="Modelica Association &amp; friends"
  version="0.0.14"
  copyright="Copyright (c) 2023"
  license="BSD-2-Clause"
  generationTool="Reference FMUs (v0.0.14)"
  generationDateAndTime="2023-06-21T09:41:30+02:00"
  variableNamingConvention="structured"
  vendorExtra="ignored"
  guid="{1AE5E10D-9521-4DE3-80B9-D0EAAA7D5AF1}"
  numberOfEventIndicators="1">

  <ModelExchange
    modelIdentifier="BouncingBall"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true">
    <SourceFiles>
      <File name="all.c"/>
    </SourceFiles>
  </ModelExchange>

  <CoSimulation
    modelIdentifier="BouncingBall"
    canHandleVariableCommunicationStepSize="true"
    canNotUseMemoryManagementFunctions="1"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="false"
    maxOutputDerivativeOrder="0"
    someFutureFlag="true">
    <SourceFiles>
      <File name="all.c"/>
    </SourceFiles>
  </CoSimulation>

  <UnitDefinitions>
    <Unit name="m">
      <BaseUnit m="1"/>
      <DisplayUnit name="cm" factor="100"/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
  </UnitDefinitions>

  <TypeDefinitions>
    <SimpleType name="Position">
      <Real quantity="Position" unit="m"/>
    </SimpleType>
    <SimpleType name="Velocity">
      <Real quantity="Velocity" unit="m/s"/>
    </SimpleType>
    <SimpleType name="Acceleration">
      <Real quantity="Acceleration" unit="m/s2"/>
    </SimpleType>
  </TypeDefinitions>

  <LogCategories>
    <Category name="logEvents" description="Log events"/>
    <Category name="logStatusError" description="Log error messages"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="3" stepSize="1e-2" vendorHint="fast"/>

  <VendorAnnotations>
    <Tool name="SomeTool">
      <Settings solver="Euler"><Option key="a" value="b"/>text content</Settings>
    </Tool>
  </VendorAnnotations>

  <ModelVariables>
    <ScalarVariable name="time" valueReference="0" causality="independent" variability="continuous" description="Simulation time">
      <Real unit="s"/>
    </ScalarVariable>
    <VendorSeparator kind="between variables"/>
    <!-- index 2 -->
    <ScalarVariable name="h" valueReference="1" causality="output" variability="continuous" initial="exact" description="Position of the ball" xyz="1">
      <Real start="1" declaredType="Position" displayUnit="cm"/>
      <Annotations>
        <Tool name="SomeTool"><Plot color="red"/></Tool>
      </Annotations>
    </ScalarVariable>
    <ScalarVariable name="der(h)" valueReference="2" causality="local" variability="continuous" initial="calculated" description="Derivative of h">
      <Real derivative="2" declaredType="Velocity"/>
    </ScalarVariable>
    <ScalarVariable name="v" valueReference="3" causality="output" variability="continuous" initial="exact" description="Velocity of the ball">
      <Real start="0" reinit="true" declaredType="Velocity"/>
    </ScalarVariable>
    <ScalarVariable name="der(v)" valueReference="4" causality="local" variability="continuous" initial="calculated" description="Derivative of v">
      <Real derivative="4" declaredType="Acceleration"/>
    </ScalarVariable>
    <ScalarVariable name="g" valueReference="5" causality="parameter" variability="fixed" initial="exact" description="Gravity acting on the ball">
      <Real start="-9.81" declaredType="Acceleration"/>
    </ScalarVariable>
    <ScalarVariable name="e" valueReference="6" causality="parameter" variability="tunable" initial="exact" description="Coefficient of restitution">
      <Real start="0.7" min="0.5" max="1"/>
    </ScalarVariable>
    <ScalarVariable name="v_min" valueReference="7" variability="constant" description="Velocity below which the ball stops bouncing">
      <Real start="0.1" declaredType="Velocity"/>
    </ScalarVariable>
    <ScalarVariable name="bounces" valueReference="8" causality="output" variability="discrete" canHandleMultipleSetPerTimeInstant="false">
      <Integer/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="2"/>
      <Unknown index="4" dependencies="" />
      <Unknown index="9" dependencies=" 2  4 " dependenciesKind="dependent  dependent"/>
    </Outputs>
    <Derivatives>
      <Unknown index="3" dependencies="4" dependenciesKind="dependent"/>
      <Unknown index="5"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="3"/>
      <Unknown index="5"/>
      <Unknown index="9"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
