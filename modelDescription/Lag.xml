<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Lag" guid="{5e026d49-c4bc-c91f-6d73-966cbf120948}" description="First-order lag tau*dy/dt = K*u - y, discretized exactly (zero-order hold) on its own grid" author="testlung contributors" version="0.1.0" license="MIT OR Apache-2.0" generationTool="testlung-fmu 0.1.0 (fmu/src/fmi2/description.rs)" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Lag" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusWarning" description="Warnings"/>
    <Category name="logStatusDiscard" description="Discarded steps"/>
    <Category name="logStatusError" description="Errors (logged even when debug logging is off)"/>
    <Category name="logStatusFatal" description="Fatal errors (logged even when debug logging is off)"/>
    <Category name="logEvents" description="Initialization and parameter changes during the run"/>
    <Category name="logCalls" description="Every API call (verbose)"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.01"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" description="Input u" causality="input" variability="continuous">
      <Real min="-1e12" max="1e12" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="y" valueReference="1" description="Output y (lags K·u by τ)" causality="output" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="k" valueReference="2" description="Control ticks done since the start" causality="output" variability="discrete" initial="calculated">
      <Integer min="0" max="2147483647"/>
    </ScalarVariable>
    <ScalarVariable name="tau" valueReference="10" description="Time constant τ" causality="parameter" variability="tunable">
      <Real unit="s" min="1e-6" max="1000000" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="gain" valueReference="11" description="Static gain K" causality="parameter" variability="tunable">
      <Real min="-1000000" max="1000000" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="y_start" valueReference="12" description="Output at the start" causality="parameter" variability="fixed">
      <Real min="-1e12" max="1e12" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="ts" valueReference="13" description="Control step Ts" causality="parameter" variability="fixed">
      <Real unit="s" min="1e-6" max="10" start="0.01"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies="4 5 6 7" dependenciesKind="dependent dependent dependent dependent"/>
      <Unknown index="3" dependencies="4 5 6 7" dependenciesKind="dependent dependent dependent dependent"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
