<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="Dahlquist"
  guid="{8c4e810f-3df3-4a00-8276-176fa3c9f000}"
  description="dx/dt = -k x + u, RK4 (rsddpg harness test FMU)"
  generationTool="hand-written"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">
  <CoSimulation
    modelIdentifier="Dahlquist"
    canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    canNotUseMemoryManagementFunctions="true"/>
  <UnitDefinitions>
    <Unit name="1/s"><BaseUnit s="-1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="Errors"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="5" stepSize="0.1"/>
  <ModelVariables>
    <!-- 1 -->
    <ScalarVariable name="x" valueReference="1" causality="output" variability="continuous" initial="exact" description="the state">
      <Real start="1"/>
    </ScalarVariable>
    <!-- 2 -->
    <ScalarVariable name="k" valueReference="2" causality="parameter" variability="fixed" initial="exact">
      <Real start="1" unit="1/s"/>
    </ScalarVariable>
    <!-- 3 -->
    <ScalarVariable name="u" valueReference="3" causality="input" variability="continuous">
      <Real start="0"/>
    </ScalarVariable>
    <!-- 4 -->
    <ScalarVariable name="steps" valueReference="4" causality="output" variability="discrete" initial="exact">
      <Integer start="0"/>
    </ScalarVariable>
    <!-- 5 -->
    <ScalarVariable name="enabled" valueReference="5" causality="parameter" variability="tunable" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <!-- 6 -->
    <ScalarVariable name="label" valueReference="6" causality="parameter" variability="tunable" initial="exact">
      <String start="dahlquist"/>
    </ScalarVariable>
    <!-- 7 -->
    <ScalarVariable name="internal_step" valueReference="7" causality="parameter" variability="fixed" initial="exact">
      <Real start="0.001" unit="s"/>
    </ScalarVariable>
    <!-- 8 -->
    <ScalarVariable name="der(x)" valueReference="8" causality="local" variability="continuous" initial="calculated">
      <Real derivative="1"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1"/>
      <Unknown index="4"/>
    </Outputs>
    <Derivatives>
      <Unknown index="8" dependencies="1 3"/>
    </Derivatives>
  </ModelStructure>
</fmiModelDescription>
