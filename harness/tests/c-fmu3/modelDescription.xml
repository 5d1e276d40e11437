<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="3.0"
  modelName="Decay3"
  description="der(x[i]) = -k x[i] + u, i = 1..3, with variables of every kind the importer reads (harness tests)"
  generationTool="rsddpg harness tests (hand-written C)"
  instantiationToken="{5b0f6a3e-2f4d-4c1e-9a57-3d0c0de30003}"
  variableNamingConvention="structured">
  <CoSimulation
    modelIdentifier="Decay3"
    canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUState="true"
    canSerializeFMUState="true"/>
  <UnitDefinitions>
    <Unit name="1/s"><BaseUnit s="-1"/></Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <Float64Type name="Rate" unit="1/s"/>
  </TypeDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="Errors"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <UInt64 name="n" valueReference="1" causality="structuralParameter" variability="fixed" start="3"/>
    <Float64 name="k" valueReference="2" causality="parameter" variability="fixed" declaredType="Rate" start="1"/>
    <Float64 name="x" valueReference="3" causality="output" variability="continuous" initial="exact" start="1 2 3">
      <Dimension valueReference="1"/>
    </Float64>
    <Float64 name="der(x)" valueReference="4" causality="local" variability="continuous" derivative="3">
      <Dimension valueReference="1"/>
    </Float64>
    <Float64 name="u" valueReference="5" causality="input" variability="continuous" start="0"/>
    <Float32 name="gain" valueReference="6" causality="parameter" variability="tunable" start="2.5"/>
    <Float32 name="y32" valueReference="7" causality="output" variability="continuous"/>
    <Int8 name="i8_in" valueReference="8" causality="input" start="-3"/>
    <Int8 name="i8_out" valueReference="9" causality="output"/>
    <UInt64 name="steps" valueReference="10" causality="output"/>
    <Int64 name="big" valueReference="11" causality="parameter" variability="tunable" start="5000000000"/>
    <Boolean name="positive" valueReference="12" causality="output"/>
    <String name="label" valueReference="13" causality="parameter" variability="fixed">
      <Start value="decay"/>
    </String>
    <String name="echo" valueReference="14" causality="output"/>
    <Binary name="blob_in" valueReference="15" causality="input">
      <Start value="cafe"/>
    </Binary>
    <Binary name="blob_out" valueReference="16" causality="output"/>
    <Float64 name="t_stop" valueReference="17" causality="parameter" variability="tunable" start="1e300"/>
    <Float64 name="M" valueReference="18" causality="parameter" variability="tunable" start="1 2 3 4">
      <Dimension start="2"/>
      <Dimension start="2"/>
    </Float64>
    <Float64 name="trace_M" valueReference="19" causality="output" variability="discrete"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="3" dependencies="3"/>
    <Output valueReference="7" dependencies="3 6"/>
    <Output valueReference="9" dependencies="8"/>
    <Output valueReference="10"/>
    <Output valueReference="12" dependencies="3"/>
    <Output valueReference="14" dependencies="13"/>
    <Output valueReference="16" dependencies="15"/>
    <Output valueReference="19" dependencies="18"/>
    <ContinuousStateDerivative valueReference="4" dependencies="3 5"/>
    <InitialUnknown valueReference="7"/>
    <InitialUnknown valueReference="9"/>
    <InitialUnknown valueReference="10"/>
    <InitialUnknown valueReference="12"/>
    <InitialUnknown valueReference="14"/>
    <InitialUnknown valueReference="16"/>
    <InitialUnknown valueReference="19"/>
    <InitialUnknown valueReference="4"/>
  </ModelStructure>
</fmiModelDescription>
