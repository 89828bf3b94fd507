<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Ventilator" guid="{e79393a5-f9a3-1f41-5fdb-9ac4f9df66a8}" description="Reference ventilator (PCV, PSV, VC-AC, CPAP): measured airway flow in, airway pressure out" author="testlung contributors" version="0.1.0" license="MIT OR Apache-2.0" generationTool="testlung-fmu 0.1.0 (fmu/src/fmi2/description.rs)" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Ventilator" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="hPa">
      <BaseUnit kg="1" m="-1" s="-2" factor="100"/>
      <DisplayUnit name="cmH2O" factor="1.01971621297793"/>
    </Unit>
    <Unit name="L/s">
      <BaseUnit m="3" s="-1" factor="0.001"/>
      <DisplayUnit name="L/min" factor="60"/>
    </Unit>
    <Unit name="L/min">
      <BaseUnit m="3" s="-1" factor="1.6666666666666667e-5"/>
    </Unit>
    <Unit name="L">
      <BaseUnit m="3" factor="0.001"/>
      <DisplayUnit name="mL" factor="1000"/>
    </Unit>
    <Unit name="%">
      <BaseUnit factor="0.01"/>
    </Unit>
    <Unit name="hPa.s/L">
      <BaseUnit kg="1" m="-4" s="-1" factor="100000"/>
    </Unit>
    <Unit name="L/hPa">
      <BaseUnit kg="-1" m="4" s="2" factor="1e-5"/>
    </Unit>
    <Unit name="1/min">
      <BaseUnit s="-1" factor="0.016666666666666666"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusWarning" description="Warnings"/>
    <Category name="logStatusDiscard" description="Discarded steps"/>
    <Category name="logStatusError" description="Errors (logged even when debug logging is off)"/>
    <Category name="logStatusFatal" description="Fatal errors (logged even when debug logging is off)"/>
    <Category name="logEvents" description="Initialization (the settings in force)"/>
    <Category name="logCalls" description="Every API call (verbose)"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="30" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="flow" valueReference="0" description="Measured airway flow at the ventilator&apos;s port, positive into the lung (TestLung&apos;s output `flow`)" causality="input" variability="continuous">
      <Real unit="L/s" min="-100" max="100" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="p_aw" valueReference="1" description="Airway pressure applied over the coming step (TestLung&apos;s input `p_aw`)" causality="output" variability="continuous" initial="calculated">
      <Real unit="hPa"/>
    </ScalarVariable>
    <ScalarVariable name="phase" valueReference="2" description="1 in inspiration, 0 in expiration" causality="output" variability="discrete" initial="calculated">
      <Integer min="0" max="1"/>
    </ScalarVariable>
    <ScalarVariable name="event" valueReference="3" description="Event of the current tick: 1 triggered breath start, 2 mandatory breath start, 3 cycle-off, 0 none" causality="output" variability="discrete" initial="calculated">
      <Integer min="0" max="3"/>
    </ScalarVariable>
    <ScalarVariable name="breaths" valueReference="4" description="Breaths started since the start" causality="output" variability="discrete" initial="calculated">
      <Integer min="0" max="2147483647"/>
    </ScalarVariable>
    <ScalarVariable name="triggered_breaths" valueReference="5" description="Patient-triggered breaths" causality="output" variability="discrete" initial="calculated">
      <Integer min="0" max="2147483647"/>
    </ScalarVariable>
    <ScalarVariable name="mandatory_breaths" valueReference="6" description="Mandatory breaths (set or backup rate)" causality="output" variability="discrete" initial="calculated">
      <Integer min="0" max="2147483647"/>
    </ScalarVariable>
    <ScalarVariable name="t_breath_start" valueReference="7" description="Time of the last breath start (-1 before the first)" causality="output" variability="continuous" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="t_cycle_off" valueReference="8" description="Time of the last cycle-off (-1 before the first)" causality="output" variability="continuous" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="vt_delivered" valueReference="9" description="Volume of the current or last inspiration (sum of the measured flow times Ts)" causality="output" variability="continuous" initial="calculated">
      <Real unit="L"/>
    </ScalarVariable>
    <ScalarVariable name="peak_flow" valueReference="10" description="Peak measured flow of the current or last inspiration" causality="output" variability="continuous" initial="calculated">
      <Real unit="L/s"/>
    </ScalarVariable>
    <ScalarVariable name="mode" valueReference="100" description="Mode: pcv (pressure control A/C), psv (pressure support), vcv (volume control A/C), cpap" causality="parameter" variability="fixed">
      <String start="psv"/>
    </ScalarVariable>
    <ScalarVariable name="trigger" valueReference="101" description="Patient trigger: flow, pressure or off" causality="parameter" variability="fixed">
      <String start="flow"/>
    </ScalarVariable>
    <ScalarVariable name="peep" valueReference="110" description="PEEP: the airway pressure of expiration" causality="parameter" variability="fixed">
      <Real unit="hPa" min="0" max="30" start="5"/>
    </ScalarVariable>
    <ScalarVariable name="p_insp" valueReference="111" description="PCV: inspiratory pressure above PEEP" causality="parameter" variability="fixed">
      <Real unit="hPa" min="0" max="60" start="10"/>
    </ScalarVariable>
    <ScalarVariable name="p_support" valueReference="112" description="PSV: pressure support above PEEP" causality="parameter" variability="fixed">
      <Real unit="hPa" min="0" max="60" start="15"/>
    </ScalarVariable>
    <ScalarVariable name="trigger_flow" valueReference="113" description="Flow trigger: sensitivity (measured flow into the lung above it starts a breath)" causality="parameter" variability="fixed">
      <Real unit="L/min" min="0.1" max="30" start="2"/>
    </ScalarVariable>
    <ScalarVariable name="trigger_pressure" valueReference="114" description="Pressure trigger: drop of the port pressure below PEEP that starts a breath" causality="parameter" variability="fixed">
      <Real unit="hPa" min="0.1" max="20" start="2"/>
    </ScalarVariable>
    <ScalarVariable name="r_exp" valueReference="115" description="Expiratory circuit resistance: p_aw = PEEP - r_exp*flow in expiration (0 = ideal PEEP source)" causality="parameter" variability="fixed">
      <Real unit="hPa.s/L" min="0" max="50" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="lockout" valueReference="116" description="Trigger lockout: no trigger for this long after cycle-off" causality="parameter" variability="fixed">
      <Real unit="s" min="0" max="5" start="0.2"/>
    </ScalarVariable>
    <ScalarVariable name="rise_time" valueReference="117" description="PCV, PSV: rise time of the linear pressure ramp from PEEP to the target" causality="parameter" variability="fixed">
      <Real unit="s" min="0" max="2" start="0.05"/>
    </ScalarVariable>
    <ScalarVariable name="cycle_off" valueReference="118" description="PSV: cycle to expiration when the flow falls below this % of the breath&apos;s peak flow" causality="parameter" variability="fixed">
      <Real unit="%" min="1" max="90" start="25"/>
    </ScalarVariable>
    <ScalarVariable name="t_insp" valueReference="119" description="PCV: inspiratory time (time-cycled)" causality="parameter" variability="fixed">
      <Real unit="s" min="0.1" max="5" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="t_insp_max" valueReference="120" description="PSV, VC-AC: inspiratory time limit" causality="parameter" variability="fixed">
      <Real unit="s" min="0.1" max="5" start="2"/>
    </ScalarVariable>
    <ScalarVariable name="rate" valueReference="121" description="PCV, VC-AC: set rate; PSV: backup (apnea) rate; 0 = no mandatory breaths" causality="parameter" variability="fixed">
      <Real unit="1/min" min="0" max="60" start="12"/>
    </ScalarVariable>
    <ScalarVariable name="vt" valueReference="122" description="VC-AC: set tidal volume (volume-cycled on the integrated measured flow)" causality="parameter" variability="fixed">
      <Real unit="L" min="0.01" max="2" start="0.15"/>
    </ScalarVariable>
    <ScalarVariable name="insp_flow" valueReference="123" description="VC-AC: inspiratory flow target (square wave)" causality="parameter" variability="fixed">
      <Real unit="L/min" min="1" max="120" start="30"/>
    </ScalarVariable>
    <ScalarVariable name="vc_compliance" valueReference="124" description="VC-AC: compliance of the flow-source realisation, p = PEEP + (e + integral(e dt)/vc_ti)/vc_compliance, e = V_ref - V" causality="parameter" variability="fixed">
      <Real unit="L/hPa" min="0.0001" max="1" start="0.019999999999999997"/>
    </ScalarVariable>
    <ScalarVariable name="vc_ti" valueReference="125" description="VC-AC: integral time of the volume-error PI law" causality="parameter" variability="fixed">
      <Real unit="s" min="0.01" max="10" start="0.2"/>
    </ScalarVariable>
    <ScalarVariable name="p_max" valueReference="126" description="Pressure limit: p_aw never exceeds it" causality="parameter" variability="fixed">
      <Real unit="hPa" min="5" max="100" start="60"/>
    </ScalarVariable>
    <ScalarVariable name="ts" valueReference="127" description="Sample step of the ventilator" causality="parameter" variability="fixed">
      <Real unit="s" min="0.0001" max="0.1" start="0.001"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="3" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="4" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="5" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="6" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="7" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="8" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="9" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="10" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="11" dependencies="1" dependenciesKind="dependent"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies="1 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="3" dependencies="1 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="4" dependencies="1 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="5" dependencies="1 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="6" dependencies="1 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="7" dependencies="1 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="8" dependencies="1 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="9" dependencies="1 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="10" dependencies="1 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="11" dependencies="1 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
