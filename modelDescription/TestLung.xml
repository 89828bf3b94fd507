<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="TestLung" guid="{69765af0-4b9f-3d0f-fde7-217ce4ebb458}" description="Mechatronic test lung with spontaneous breathing (bellow + voice coil actuator, H-infinity loop-shaping flow control) after Lohse et al., Robust Flow Control in a Mechatronic Test Lung with Spontaneous Breathing; equation numbers in the variable descriptions are that paper&apos;s: airway pressure in, test-lung flow out" author="testlung contributors" version="0.1.0" license="MIT OR Apache-2.0" generationTool="testlung-fmu 0.1.0 (fmu/src/fmi2/description.rs)" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="TestLung" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="hPa">
      <BaseUnit kg="1" m="-1" s="-2" factor="100"/>
      <DisplayUnit name="cmH2O" factor="1.01971621297793"/>
    </Unit>
    <Unit name="L/s">
      <BaseUnit m="3" s="-1" factor="0.001"/>
      <DisplayUnit name="L/min" factor="60"/>
    </Unit>
    <Unit name="L">
      <BaseUnit m="3" factor="0.001"/>
      <DisplayUnit name="mL" factor="1000"/>
    </Unit>
    <Unit name="mm">
      <BaseUnit m="1" factor="0.001"/>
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
    <Unit name="kg">
      <BaseUnit kg="1"/>
    </Unit>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2"/>
    </Unit>
    <Unit name="N/m">
      <BaseUnit kg="1" s="-2"/>
    </Unit>
    <Unit name="N.s/m">
      <BaseUnit kg="1" s="-1"/>
    </Unit>
    <Unit name="m2">
      <BaseUnit m="2"/>
    </Unit>
    <Unit name="N/A">
      <BaseUnit kg="1" m="1" s="-2" A="-1"/>
    </Unit>
    <Unit name="V">
      <BaseUnit kg="1" m="2" s="-3" A="-1"/>
    </Unit>
    <Unit name="Ohm">
      <BaseUnit kg="1" m="2" s="-3" A="-2"/>
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2"/>
    </Unit>
    <Unit name="%/(L/s)">
      <BaseUnit m="-3" s="1" factor="10"/>
    </Unit>
    <Unit name="%/L">
      <BaseUnit m="-3" factor="10"/>
    </Unit>
    <Unit name="1">
      <BaseUnit/>
    </Unit>
    <Unit name="mL">
      <BaseUnit m="3" factor="1e-6"/>
    </Unit>
    <Unit name="hPa.s2/L2">
      <BaseUnit kg="1" m="-7" factor="1e8"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusWarning" description="Warnings"/>
    <Category name="logStatusDiscard" description="Discarded steps"/>
    <Category name="logStatusError" description="Errors (logged even when debug logging is off)"/>
    <Category name="logStatusFatal" description="Fatal errors (logged even when debug logging is off)"/>
    <Category name="logEvents" description="Initialization, re-synthesis, parameter changes during the run"/>
    <Category name="logCalls" description="Every API call (verbose)"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="300" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="p_aw" valueReference="0" description="Airway pressure at the test-lung entrance (from the ventilator)" causality="input" variability="continuous">
      <Real unit="hPa" min="-100" max="200" start="5"/>
    </ScalarVariable>
    <ScalarVariable name="ventilator_phase" valueReference="41" description="The ventilator&apos;s phase over the coming communication step, 1 inspiration, 0 expiration (Ventilator.fmu: `phase`): what the on-line breath analysis segments on with monitor.breath_segment = &quot;phase&quot;, which needs it set before every fmi2DoStep; no output depends on it at the same instant, and the other rules ignore it" causality="input" variability="discrete">
      <Integer min="0" max="1" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="flow" valueReference="1" description="Measured airway flow of the test lung, positive into the lung" causality="output" variability="continuous" initial="calculated">
      <Real unit="L/s"/>
    </ScalarVariable>
    <ScalarVariable name="volume" valueReference="2" description="Plate volume A·h of the true plate height above the lower end stop (not the lung model&apos;s volume, no FRC offset)" causality="output" variability="continuous" initial="calculated">
      <Real unit="L"/>
    </ScalarVariable>
    <ScalarVariable name="h" valueReference="3" description="Measured plate height above the lower end stop" causality="output" variability="continuous" initial="calculated">
      <Real unit="mm"/>
    </ScalarVariable>
    <ScalarVariable name="u" valueReference="4" description="PWM duty written to the VCA (positive pushes the plate up)" causality="output" variability="continuous" initial="calculated">
      <Real unit="%"/>
    </ScalarVariable>
    <ScalarVariable name="flow_ref" valueReference="5" description="Reference flow (mean over the coming control step)" causality="output" variability="continuous" initial="calculated">
      <Real unit="L/s"/>
    </ScalarVariable>
    <ScalarVariable name="h_ref" valueReference="6" description="Reference plate height h*" causality="output" variability="continuous" initial="calculated">
      <Real unit="mm"/>
    </ScalarVariable>
    <ScalarVariable name="p_mus" valueReference="7" description="Muscle pressure of the lung model (0 when replaying)" causality="output" variability="continuous" initial="calculated">
      <Real unit="hPa"/>
    </ScalarVariable>
    <ScalarVariable name="p_aw_meas" valueReference="8" description="Measured airway pressure (with sensor noise)" causality="output" variability="continuous" initial="calculated">
      <Real unit="hPa"/>
    </ScalarVariable>
    <ScalarVariable name="p_bel" valueReference="9" description="Measured pressure at the plate" causality="output" variability="continuous" initial="calculated">
      <Real unit="hPa"/>
    </ScalarVariable>
    <ScalarVariable name="flow_true" valueReference="10" description="True flow of the virtual rig (no sensor noise)" causality="output" variability="continuous" initial="calculated">
      <Real unit="L/s"/>
    </ScalarVariable>
    <ScalarVariable name="h_true" valueReference="11" description="True plate height of the virtual rig" causality="output" variability="continuous" initial="calculated">
      <Real unit="mm"/>
    </ScalarVariable>
    <ScalarVariable name="u_demand" valueReference="12" description="Duty demanded by feedback + feed-forward, before saturation" causality="output" variability="continuous" initial="calculated">
      <Real unit="%"/>
    </ScalarVariable>
    <ScalarVariable name="saturated" valueReference="13" description="Whether the duty demand exceeded the duty limit" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="lung_volume" valueReference="14" description="Patient lung volume above its relaxed volume (sum of the compartments; sigmoid: the curve&apos;s volume)" causality="output" variability="continuous" initial="calculated">
      <Real unit="L"/>
    </ScalarVariable>
    <ScalarVariable name="lung_volume_1" valueReference="15" description="Volume of compartment 1" causality="output" variability="continuous" initial="calculated">
      <Real unit="L"/>
    </ScalarVariable>
    <ScalarVariable name="lung_volume_2" valueReference="16" description="Volume of compartment 2 (0 with one compartment)" causality="output" variability="continuous" initial="calculated">
      <Real unit="L"/>
    </ScalarVariable>
    <ScalarVariable name="lung_flow_1" valueReference="17" description="Flow into compartment 1 (mean over the coming step)" causality="output" variability="continuous" initial="calculated">
      <Real unit="L/s"/>
    </ScalarVariable>
    <ScalarVariable name="lung_flow_2" valueReference="18" description="Flow into compartment 2 (opposite signs of the two: pendelluft)" causality="output" variability="continuous" initial="calculated">
      <Real unit="L/s"/>
    </ScalarVariable>
    <ScalarVariable name="p_alv_1" valueReference="19" description="Alveolar pressure of compartment 1 (elastic recoil + p_mus)" causality="output" variability="continuous" initial="calculated">
      <Real unit="hPa"/>
    </ScalarVariable>
    <ScalarVariable name="p_alv_2" valueReference="20" description="Alveolar pressure of compartment 2" causality="output" variability="continuous" initial="calculated">
      <Real unit="hPa"/>
    </ScalarVariable>
    <ScalarVariable name="effort_phase" valueReference="21" description="Effort phase: 0 rest, 1 inspiratory, 2 expiratory" causality="output" variability="discrete" initial="calculated">
      <Integer min="0" max="2147483647"/>
    </ScalarVariable>
    <ScalarVariable name="onset_count" valueReference="22" description="Effort onsets so far (increments at the exact step of each onset)" causality="output" variability="discrete" initial="calculated">
      <Integer min="0" max="2147483647"/>
    </ScalarVariable>
    <ScalarVariable name="time_since_onset" valueReference="23" description="Time since the last effort onset (0 before the first)" causality="output" variability="continuous" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="rig_on_stop" valueReference="24" description="The plate rests on an end stop: the rig cannot deliver the patient&apos;s flow" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="tracking_ok" valueReference="25" description="False while the flow error exceeds monitor.flow_error for longer than monitor.flow_error_time" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="rig_volume_ok" valueReference="37" description="False while the last reference cycle&apos;s tidal volume was not delivered: the true plate volume&apos;s excursion over the cycle missed the reference&apos;s by more than monitor.volume_error and monitor.volume_floor (true before the first scored cycle; docs/patients.md §12)" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="rig_volume_error" valueReference="38" description="Last scored reference cycle: (delivered − reference) tidal excursion / reference, negative = the rig delivered less (0 before the first)" causality="output" variability="discrete" initial="calculated">
      <Real unit="%"/>
    </ScalarVariable>
    <ScalarVariable name="rig_volume_cycles" valueReference="39" description="Reference cycles scored by the tidal-volume criterion so far (rig_volume_ok and rig_volume_error change when this does)" causality="output" variability="discrete" initial="calculated">
      <Integer min="0" max="2147483647"/>
    </ScalarVariable>
    <ScalarVariable name="breath_count" valueReference="26" description="Breaths the on-line analysis has made final (a breath is final at the next breath&apos;s start — under the flow rule once that one has inspired 0.5 mL — a triggered one also once its effort&apos;s p_mus nadir is confirmed); the breath_* outputs below are that breath&apos;s and change only when this count does; it rises by one at a time — breaths final at the same step are shown one per step, in the FMU one per communication step" causality="output" variability="discrete" initial="calculated">
      <Integer min="0" max="2147483647"/>
    </ScalarVariable>
    <ScalarVariable name="breath_vt_insp" valueReference="27" description="Last final breath: inspired volume V(end of inspiration) − V(start), from the plate volume" causality="output" variability="discrete" initial="calculated">
      <Real unit="mL"/>
    </ScalarVariable>
    <ScalarVariable name="breath_vt_exp" valueReference="28" description="Last final breath: expired volume V(end of inspiration) − V(next start)" causality="output" variability="discrete" initial="calculated">
      <Real unit="mL"/>
    </ScalarVariable>
    <ScalarVariable name="breath_pip" valueReference="29" description="Last final breath: peak airway pressure over the inspiration" causality="output" variability="discrete" initial="calculated">
      <Real unit="hPa"/>
    </ScalarVariable>
    <ScalarVariable name="breath_peep" valueReference="30" description="Last final breath: end-expiratory airway pressure before it (before the trigger dip of its effort)" causality="output" variability="discrete" initial="calculated">
      <Real unit="hPa"/>
    </ScalarVariable>
    <ScalarVariable name="breath_t_i" valueReference="31" description="Last final breath: inspiratory time T_i" causality="output" variability="discrete" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="breath_trigger_delay" valueReference="32" description="Last final breath: effort onset → the first sample with p_aw above its pre-effort value + 0.5 hPa; 0 when not computable (untriggered or double-triggered breath)" causality="output" variability="discrete" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="breath_cycling_delay" valueReference="33" description="Last final breath: end of inspiration − end of the effort&apos;s neural inspiration (p_mus nadir), negative = premature; 0 when not computable (untriggered breath)" causality="output" variability="discrete" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="breath_asynchrony" valueReference="34" description="Last final breath: asynchrony bit set, 0 synchronous; 1 double trigger, 2 auto-trigger, 4 premature cycling, 8 delayed cycling, 16 reverse trigger (docs/ventilation.md § Asynchrony)" causality="output" variability="discrete" initial="calculated">
      <Integer min="0" max="2147483647"/>
    </ScalarVariable>
    <ScalarVariable name="breath_asynchrony_index" valueReference="35" description="Running asynchrony index over the final breaths: 100·(asynchronous breaths + their ineffective efforts)/(breaths + their ineffective efforts)" causality="output" variability="discrete" initial="calculated">
      <Real unit="%"/>
    </ScalarVariable>
    <ScalarVariable name="breath_mandatory" valueReference="40" description="Last final breath: untriggered and at the ventilator&apos;s set or backup interval after the previous start (monitor.backup_rate): time-triggered, not an auto-trigger; false when the rate is not set" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="breath_triggered" valueReference="36" description="Last final breath: an effort was in progress at its start (patient-triggered)" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="patient" valueReference="90" description="Patient preset (docs/patients.md); setting it rewrites every lung.* and effort.* key and the breath analysis&apos; monitor.breath_flow_on/_off (sized for its flow), later keys override" causality="parameter" variability="fixed">
      <String start="paper"/>
    </ScalarVariable>
    <ScalarVariable name="scenario" valueReference="91" description="Scenario file (TOML timeline of parameter changes, docs/patients.md §9); absolute, or relative to the FMU resources / the config file" causality="parameter" variability="fixed">
      <String start=""/>
    </ScalarVariable>
    <ScalarVariable name="lung.resistance" valueReference="100" description="Airway resistance R of the lung model, eq. (14) of Lohse et al." causality="parameter" variability="tunable">
      <Real unit="hPa.s/L" min="0.01" max="100" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="lung.compliance" valueReference="101" description="Compliance C of the lung model, eq. (14) of Lohse et al." causality="parameter" variability="tunable">
      <Real unit="L/hPa" min="0.0001" max="0.5" start="0.014999999999999998"/>
    </ScalarVariable>
    <ScalarVariable name="lung.k2" valueReference="102" description="Rohrer K2 of inspiration: ΔP = K1·q + K2·q·|q|, K1 = lung.resistance (0 = linear)" causality="parameter" variability="tunable">
      <Real unit="hPa.s2/L2" min="0" max="200" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="lung.resistance_exp" valueReference="103" description="Expiratory K1 (0 = the inspiratory law both ways)" causality="parameter" variability="tunable">
      <Real unit="hPa.s/L" min="0" max="100" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="lung.k2_exp" valueReference="104" description="Expiratory K2 (used when lung.resistance_exp &gt; 0)" causality="parameter" variability="tunable">
      <Real unit="hPa.s2/L2" min="0" max="200" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="lung.tube" valueReference="105" description="Endotracheal tube in series by inner diameter: none, 6.0, 6.5, 7.0, 7.5, 8.0 (mm; Futagawa et al. 2017)" causality="parameter" variability="fixed">
      <String start="none"/>
    </ScalarVariable>
    <ScalarVariable name="lung.compliance_model" valueReference="106" description="Elastic law of compartment 1: linear (lung.compliance) or sigmoid (Venegas et al. 1998)" causality="parameter" variability="fixed">
      <String start="linear"/>
    </ScalarVariable>
    <ScalarVariable name="lung.sigmoid_a" valueReference="107" description="Venegas a: lower asymptote volume" causality="parameter" variability="tunable">
      <Real unit="L" min="-5" max="5" start="-0.04"/>
    </ScalarVariable>
    <ScalarVariable name="lung.sigmoid_b" valueReference="108" description="Venegas b: volume between the asymptotes" causality="parameter" variability="tunable">
      <Real unit="L" min="0.001" max="10" start="1.2"/>
    </ScalarVariable>
    <ScalarVariable name="lung.sigmoid_c" valueReference="109" description="Venegas c: pressure of maximum compliance" causality="parameter" variability="tunable">
      <Real unit="hPa" min="-50" max="100" start="20"/>
    </ScalarVariable>
    <ScalarVariable name="lung.sigmoid_d" valueReference="115" description="Venegas d: width of the steep part" causality="parameter" variability="tunable">
      <Real unit="hPa" min="0.1" max="50" start="6"/>
    </ScalarVariable>
    <ScalarVariable name="lung.compartments" valueReference="116" description="Compartments behind the shared airway (1 or 2)" causality="parameter" variability="fixed">
      <Integer min="1" max="2" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="lung.resistance_1" valueReference="117" description="Resistance of compartment 1 (&gt; 0 with two compartments)" causality="parameter" variability="tunable">
      <Real unit="hPa.s/L" min="0" max="100" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="lung.resistance_2" valueReference="118" description="Resistance of compartment 2" causality="parameter" variability="tunable">
      <Real unit="hPa.s/L" min="0.01" max="100" start="20"/>
    </ScalarVariable>
    <ScalarVariable name="lung.compliance_2" valueReference="119" description="Compliance of compartment 2 (linear)" causality="parameter" variability="tunable">
      <Real unit="L/hPa" min="0.0001" max="0.5" start="0.019999999999999997"/>
    </ScalarVariable>
    <ScalarVariable name="effort.enabled" valueReference="110" description="Spontaneous breathing on (p_mus, eqs. (15)-(17) of Lohse et al.) or a passive lung" causality="parameter" variability="tunable">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="effort.amplitude" valueReference="111" description="Muscle pressure amplitude p̂_mus, eqs. (15)-(17) of Lohse et al." causality="parameter" variability="tunable">
      <Real unit="hPa" min="0" max="50" start="10"/>
    </ScalarVariable>
    <ScalarVariable name="effort.rate" valueReference="112" description="Spontaneous breathing rate f_mus" causality="parameter" variability="tunable">
      <Real unit="1/min" min="1" max="120" start="15"/>
    </ScalarVariable>
    <ScalarVariable name="effort.t_insp" valueReference="113" description="Inspiratory time T_i (T_i + T_e ≤ 1/f_mus)" causality="parameter" variability="tunable">
      <Real unit="s" min="0.05" max="30" start="1.3"/>
    </ScalarVariable>
    <ScalarVariable name="effort.t_exp" valueReference="114" description="Expiratory time T_e (T_i + T_e ≤ 1/f_mus)" causality="parameter" variability="tunable">
      <Real unit="s" min="0.05" max="30" start="1.5"/>
    </ScalarVariable>
    <ScalarVariable name="effort.shape" valueReference="120" description="p_mus waveform: paper, continuous, half-sine, trapezoid, fresnel (docs/patients.md §5)" causality="parameter" variability="fixed">
      <String start="paper"/>
    </ScalarVariable>
    <ScalarVariable name="effort.rise" valueReference="121" description="Trapezoid: rise time, % of the breath" causality="parameter" variability="tunable">
      <Real unit="%" min="0" max="100" start="30"/>
    </ScalarVariable>
    <ScalarVariable name="effort.hold" valueReference="122" description="Trapezoid: hold time, % of the breath" causality="parameter" variability="tunable">
      <Real unit="%" min="0" max="100" start="10"/>
    </ScalarVariable>
    <ScalarVariable name="effort.release" valueReference="123" description="Trapezoid: release time, % of the breath" causality="parameter" variability="tunable">
      <Real unit="%" min="0" max="100" start="20"/>
    </ScalarVariable>
    <ScalarVariable name="effort.p01" valueReference="124" description="Fresnel: occlusion pressure P0.1 (sets the amplitude)" causality="parameter" variability="tunable">
      <Real unit="hPa" min="0" max="30" start="2"/>
    </ScalarVariable>
    <ScalarVariable name="effort.cv_rate" valueReference="125" description="Breath-to-breath coefficient of variation of the rate" causality="parameter" variability="tunable">
      <Real unit="%" min="0" max="30" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="effort.cv_amplitude" valueReference="126" description="Breath-to-breath coefficient of variation of the amplitude" causality="parameter" variability="tunable">
      <Real unit="%" min="0" max="30" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="effort.seed" valueReference="127" description="Seed of the breath-to-breath variability" causality="parameter" variability="fixed">
      <Integer min="0" max="2147483647" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="effort.sigh_every" valueReference="128" description="A sigh every N breaths (0 = none)" causality="parameter" variability="tunable">
      <Integer min="0" max="1000" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="effort.sigh_factor" valueReference="129" description="Amplitude factor of a sigh" causality="parameter" variability="tunable">
      <Real unit="1" min="1" max="5" start="2"/>
    </ScalarVariable>
    <ScalarVariable name="effort.cough_every" valueReference="130" description="A cough every N breaths (0 = none)" causality="parameter" variability="tunable">
      <Integer min="0" max="1000" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="effort.cough_amplitude" valueReference="131" description="Cough: peak of the positive (expiratory) half-sine pulse added to p_mus from the end of neural inspiration (added to the relaxing effort, so p_mus itself peaks lower: 24.6 hPa for 30 on normal_adult)" causality="parameter" variability="tunable">
      <Real unit="hPa" min="0" max="150" start="50"/>
    </ScalarVariable>
    <ScalarVariable name="effort.cough_duration" valueReference="132" description="Cough: duration of the pulse" causality="parameter" variability="tunable">
      <Real unit="s" min="0" max="2" start="0.3"/>
    </ScalarVariable>
    <ScalarVariable name="effort.apnea_every" valueReference="133" description="An apnea after every N breaths (0 = none)" causality="parameter" variability="tunable">
      <Integer min="0" max="1000" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="effort.apnea_duration" valueReference="134" description="Duration of an apnea" causality="parameter" variability="tunable">
      <Real unit="s" min="0" max="120" start="10"/>
    </ScalarVariable>
    <ScalarVariable name="monitor.flow_error" valueReference="700" description="Flow error |V̇* − V̇| above which the rig is not tracking" causality="parameter" variability="fixed">
      <Real unit="L/s" min="0.001" max="10" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="monitor.flow_error_time" valueReference="701" description="How long the flow error must last before tracking_ok turns false" causality="parameter" variability="fixed">
      <Real unit="s" min="0.001" max="10" start="0.05"/>
    </ScalarVariable>
    <ScalarVariable name="monitor.volume_error" valueReference="703" description="Tidal volume error per reference cycle (|delivered − reference| excursion / reference) above which rig_volume_ok turns false" causality="parameter" variability="fixed">
      <Real unit="%" min="1" max="100" start="10"/>
    </ScalarVariable>
    <ScalarVariable name="monitor.backup_rate" valueReference="705" description="The coupled ventilator&apos;s set (PCV, VC-AC) or backup (PSV) rate, for the on-line analysis: an untriggered breath at least 95 % of that interval after the previous start is mandatory, not an auto-trigger (0 = not known: every untriggered breath is an auto-trigger)" causality="parameter" variability="fixed">
      <Real unit="1/min" min="0" max="60" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="monitor.breath_flow_on" valueReference="706" description="On-line analysis, flow rule: a candidate inspiration starts at a flow above this (analyze&apos;s flow_on); a patient preset sets its own (10 % of its peak inspiratory flow, at most 0.05 L/s)" causality="parameter" variability="fixed">
      <Real unit="L/s" min="0.001" max="1" start="0.05"/>
    </ScalarVariable>
    <ScalarVariable name="monitor.breath_flow_off" valueReference="707" description="On-line analysis, flow rule: an inspiration ends at a flow below minus this (analyze&apos;s flow_off); a patient preset sets its own" causality="parameter" variability="fixed">
      <Real unit="L/s" min="0" max="1" start="0.05"/>
    </ScalarVariable>
    <ScalarVariable name="monitor.breath_min_volume" valueReference="708" description="On-line analysis, flow rule: a candidate inspiration is a breath once it has inspired this; one whose flow falls to zero first is noise, part of the expiration (analyze&apos;s min_insp_volume)" causality="parameter" variability="fixed">
      <Real unit="mL" min="0" max="100" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="monitor.volume_floor" valueReference="704" description="Absolute floor of the tidal-volume criterion: a cycle fails only if it misses by more than this too; a cycle whose reference excursion is below it is not scored" causality="parameter" variability="fixed">
      <Real unit="mL" min="0" max="1000" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="monitor.breath_segment" valueReference="702" description="Breath segmentation of the on-line analysis (breath_* outputs): flow (inspiratory flow; spontaneous breathing too), pressure (the ventilator&apos;s pressure cycles) or phase (the in-process ventilator&apos;s own phase: simulate --ventilator only); docs/ventilation.md" causality="parameter" variability="fixed">
      <String start="flow"/>
    </ScalarVariable>
    <ScalarVariable name="plant.mass" valueReference="200" description="Design model: moving mass m" causality="parameter" variability="fixed">
      <Real unit="kg" min="0.01" max="100" start="0.95"/>
    </ScalarVariable>
    <ScalarVariable name="plant.damping" valueReference="201" description="Design model: damping d" causality="parameter" variability="fixed">
      <Real unit="N.s/m" min="0" max="10000" start="81"/>
    </ScalarVariable>
    <ScalarVariable name="plant.stiffness" valueReference="202" description="Design model: bellow spring k" causality="parameter" variability="fixed">
      <Real unit="N/m" min="0" max="100000" start="157"/>
    </ScalarVariable>
    <ScalarVariable name="plant.area" valueReference="203" description="Design model: bellow cross-section A" causality="parameter" variability="fixed">
      <Real unit="m2" min="0.0001" max="1" start="0.0124"/>
    </ScalarVariable>
    <ScalarVariable name="plant.force_constant" valueReference="204" description="Design model: VCA force constant K_vc" causality="parameter" variability="fixed">
      <Real unit="N/A" min="0.01" max="1000" start="17"/>
    </ScalarVariable>
    <ScalarVariable name="plant.supply_voltage" valueReference="205" description="Design model: VCA supply voltage V_vc" causality="parameter" variability="fixed">
      <Real unit="V" min="0.1" max="1000" start="24"/>
    </ScalarVariable>
    <ScalarVariable name="plant.coil_resistance" valueReference="206" description="Design model: VCA coil resistance R_vc" causality="parameter" variability="fixed">
      <Real unit="Ohm" min="0.01" max="1000" start="5.37"/>
    </ScalarVariable>
    <ScalarVariable name="rig.size" valueReference="322" description="Virtual rig: paper (0.36 L) or adult (1.5 L, a virtual rig, not the paper&apos;s hardware); rewrites rig.*, plant.*, control.h_scale and h*, later keys override" causality="parameter" variability="fixed">
      <String start="paper"/>
    </ScalarVariable>
    <ScalarVariable name="rig.mass" valueReference="300" description="Virtual rig: true moving mass" causality="parameter" variability="fixed">
      <Real unit="kg" min="0.01" max="100" start="0.95"/>
    </ScalarVariable>
    <ScalarVariable name="rig.damping" valueReference="301" description="Virtual rig: true damping" causality="parameter" variability="fixed">
      <Real unit="N.s/m" min="0" max="10000" start="81"/>
    </ScalarVariable>
    <ScalarVariable name="rig.stiffness" valueReference="302" description="Virtual rig: true bellow spring" causality="parameter" variability="fixed">
      <Real unit="N/m" min="0" max="100000" start="157"/>
    </ScalarVariable>
    <ScalarVariable name="rig.area" valueReference="303" description="Virtual rig: true bellow cross-section" causality="parameter" variability="fixed">
      <Real unit="m2" min="0.0001" max="1" start="0.0124"/>
    </ScalarVariable>
    <ScalarVariable name="rig.force_constant" valueReference="304" description="Virtual rig: true VCA force constant" causality="parameter" variability="fixed">
      <Real unit="N/A" min="0.01" max="1000" start="17"/>
    </ScalarVariable>
    <ScalarVariable name="rig.supply_voltage" valueReference="305" description="Virtual rig: true supply voltage" causality="parameter" variability="fixed">
      <Real unit="V" min="0.1" max="1000" start="24"/>
    </ScalarVariable>
    <ScalarVariable name="rig.coil_resistance" valueReference="306" description="Virtual rig: true coil resistance" causality="parameter" variability="fixed">
      <Real unit="Ohm" min="0.01" max="1000" start="5.37"/>
    </ScalarVariable>
    <ScalarVariable name="rig.gravity" valueReference="307" description="Gravity on the moving mass (0 = off)" causality="parameter" variability="fixed">
      <Real unit="m/s2" min="0" max="20" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="rig.virtual_enabled" valueReference="308" description="Virtual force and spring of eq. (5) of Lohse et al. active (identification aids)" causality="parameter" variability="fixed">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="rig.virtual_force" valueReference="309" description="Virtual downward force F_vt, eq. (5) of Lohse et al." causality="parameter" variability="fixed">
      <Real unit="N" min="0" max="100" start="5.3"/>
    </ScalarVariable>
    <ScalarVariable name="rig.virtual_spring" valueReference="310" description="Virtual spring k_vt, eq. (5) of Lohse et al." causality="parameter" variability="fixed">
      <Real unit="N/m" min="0" max="10000" start="490"/>
    </ScalarVariable>
    <ScalarVariable name="rig.virtual_rest" valueReference="311" description="Rest length of the virtual spring, eq. (5) of Lohse et al." causality="parameter" variability="fixed">
      <Real unit="mm" min="0" max="200" start="16.6"/>
    </ScalarVariable>
    <ScalarVariable name="rig.friction" valueReference="312" description="Coulomb friction force (0 = off)" causality="parameter" variability="fixed">
      <Real unit="N" min="0" max="50" start="2"/>
    </ScalarVariable>
    <ScalarVariable name="rig.stroke" valueReference="313" description="Stroke between the hard end stops" causality="parameter" variability="fixed">
      <Real unit="mm" min="5" max="200" start="33"/>
    </ScalarVariable>
    <ScalarVariable name="rig.margin" valueReference="314" description="Safety margin kept at both ends of the stroke" causality="parameter" variability="fixed">
      <Real unit="mm" min="0" max="20" start="2"/>
    </ScalarVariable>
    <ScalarVariable name="rig.duty_limit" valueReference="315" description="PWM duty magnitude limit" causality="parameter" variability="fixed">
      <Real unit="%" min="1" max="100" start="100"/>
    </ScalarVariable>
    <ScalarVariable name="rig.noise_h" valueReference="316" description="Height sensor noise (standard deviation)" causality="parameter" variability="fixed">
      <Real unit="mm" min="0" max="5" start="0.02"/>
    </ScalarVariable>
    <ScalarVariable name="rig.noise_flow" valueReference="317" description="Flow sensor noise (standard deviation)" causality="parameter" variability="fixed">
      <Real unit="L/s" min="0" max="1" start="0.005"/>
    </ScalarVariable>
    <ScalarVariable name="rig.flow_offset" valueReference="321" description="Constant zero offset of the flow sensor" causality="parameter" variability="fixed">
      <Real unit="L/s" min="-1" max="1" start="0.001"/>
    </ScalarVariable>
    <ScalarVariable name="rig.noise_p" valueReference="318" description="Pressure sensor noise (standard deviation)" causality="parameter" variability="fixed">
      <Real unit="hPa" min="0" max="10" start="0.01"/>
    </ScalarVariable>
    <ScalarVariable name="rig.seed" valueReference="319" description="Seed of the sensor noise (equal seeds, equal runs)" causality="parameter" variability="fixed">
      <Integer min="0" max="2147483647" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="rig.delay_steps" valueReference="320" description="Actuator transport delay in control steps" causality="parameter" variability="fixed">
      <Integer min="0" max="10000" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="control.kind" valueReference="400" description="Controller: hinf-2dof (default: the paper&apos;s H∞ loop shaping + reference feed-forward and friction compensation), hinf-2dof-learn (hinf-2dof + learning across breaths), hinf (the paper&apos;s H∞ loop shaping alone, the paper experiments&apos; headline), pi (flow PI baseline) or ideal" causality="parameter" variability="fixed">
      <String start="hinf-2dof"/>
    </ScalarVariable>
    <ScalarVariable name="control.h_scale" valueReference="401" description="Scaling h_max of D_e, eq. (12) of Lohse et al." causality="parameter" variability="fixed">
      <Real unit="mm" min="1" max="1000" start="35"/>
    </ScalarVariable>
    <ScalarVariable name="control.flow_scale" valueReference="402" description="Scaling V̇_max of D_e, eq. (12) of Lohse et al." causality="parameter" variability="fixed">
      <Real unit="L/s" min="0.01" max="100" start="1.7999999999999998"/>
    </ScalarVariable>
    <ScalarVariable name="control.w_h_gain" valueReference="403" description="Height weight gain of W2, eq. (13) of Lohse et al." causality="parameter" variability="fixed">
      <Real unit="1" min="0.001" max="1000" start="1.77"/>
    </ScalarVariable>
    <ScalarVariable name="control.w_h_tau" valueReference="404" description="Height weight low-pass time constant, eq. (13) of Lohse et al." causality="parameter" variability="fixed">
      <Real unit="s" min="0.001" max="10000" start="80"/>
    </ScalarVariable>
    <ScalarVariable name="control.w_f_gain" valueReference="405" description="Flow weight gain of W2, eq. (13) of Lohse et al." causality="parameter" variability="fixed">
      <Real unit="1" min="0.001" max="10000" start="17.8"/>
    </ScalarVariable>
    <ScalarVariable name="control.w_f_zero" valueReference="406" description="Flow weight zero time constant, eq. (13) of Lohse et al." causality="parameter" variability="fixed">
      <Real unit="s" min="0" max="100" start="0.02"/>
    </ScalarVariable>
    <ScalarVariable name="control.w_f_tau" valueReference="407" description="Flow weight low-pass time constant, eq. (13) of Lohse et al." causality="parameter" variability="fixed">
      <Real unit="s" min="0.0001" max="10000" start="2"/>
    </ScalarVariable>
    <ScalarVariable name="control.gamma_factor" valueReference="408" description="γ = factor·γ_min (1 = optimal)" causality="parameter" variability="fixed">
      <Real unit="1" min="1" max="10" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="control.order" valueReference="409" description="Order of the reduced H∞ controller (0 = full order)" causality="parameter" variability="fixed">
      <Integer min="0" max="8" start="3"/>
    </ScalarVariable>
    <ScalarVariable name="control.reduction" valueReference="410" description="Reduction: matchdc (balanced residualization) or truncate" causality="parameter" variability="fixed">
      <String start="matchdc"/>
    </ScalarVariable>
    <ScalarVariable name="control.pi_kp" valueReference="411" description="PI baseline: proportional gain on the flow error" causality="parameter" variability="fixed">
      <Real unit="%/(L/s)" min="0" max="10000" start="30"/>
    </ScalarVariable>
    <ScalarVariable name="control.pi_ki" valueReference="412" description="PI baseline: integral gain on the flow error" causality="parameter" variability="fixed">
      <Real unit="%/L" min="0" max="1000000" start="300"/>
    </ScalarVariable>
    <ScalarVariable name="control.pressure_feedforward" valueReference="413" description="Feed-forward of the measured bellow pressure force p_bel·A" causality="parameter" variability="fixed">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="control.ff_lead" valueReference="800" description="hinf-2dof: preview of the reference feed-forward, steps (the actuator delay it compensates)" causality="parameter" variability="fixed">
      <Integer min="0" max="100" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="control.friction_comp" valueReference="801" description="hinf-2dof: Coulomb friction F_c compensated in the reference velocity&apos;s direction (identify --fit friction)" causality="parameter" variability="fixed">
      <Real unit="N" min="0" max="50" start="2"/>
    </ScalarVariable>
    <ScalarVariable name="control.friction_band" valueReference="802" description="hinf-2dof: reference flow below which the friction compensation fades out linearly (band around v = 0)" causality="parameter" variability="fixed">
      <Real unit="L/s" min="0.0001" max="1" start="0.02"/>
    </ScalarVariable>
    <ScalarVariable name="control.friction_lead" valueReference="803" description="hinf-2dof: lead of the friction compensation&apos;s direction (the reference velocity this far ahead)" causality="parameter" variability="fixed">
      <Real unit="s" min="0" max="1" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="control.breakaway" valueReference="807" description="hinf-2dof: extra break-away force at an effort onset from rest, as a fraction of control.friction_comp, beyond the full compensation and the cancelled preload (control.breakaway_preload; the preview sees the onset coming)" causality="parameter" variability="fixed">
      <Real min="0" max="2" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="control.breakaway_time" valueReference="808" description="hinf-2dof: break-away window after an effort onset: the extra force latched at the onset fades out linearly over it (0 = off)" causality="parameter" variability="fixed">
      <Real unit="s" min="0" max="1" start="0.08"/>
    </ScalarVariable>
    <ScalarVariable name="control.breakaway_preload" valueReference="809" description="hinf-2dof: fraction of the resting plate&apos;s estimated preload (net non-friction force by the nominal model from the issued duty, measured height and pressures, clamped to ±control.friction_comp) that the break-away cancels at an effort onset; 0 = the fixed break-away alone" causality="parameter" variability="fixed">
      <Real min="0" max="1" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="control.breakaway_reversal" valueReference="810" description="hinf-2dof: the break-away also at the reversal of a spontaneous breath (the first step after the end of the inspiratory effort, in the expiratory direction, unless the previewed reference is then still through the friction band upwards): auto (for effort.shape continuous and trapezoid, where it was measured to help), on or off" causality="parameter" variability="fixed">
      <String start="auto"/>
    </ScalarVariable>
    <ScalarVariable name="control.learn_gain" valueReference="804" description="hinf-2dof-learn: learning gain γ of u_{j+1} = Q(u_j + γ z^n e_j) (flow error of the previous breath → duty); refused if the convergence check fails" causality="parameter" variability="fixed">
      <Real unit="%/(L/s)" min="0" max="100000" start="20"/>
    </ScalarVariable>
    <ScalarVariable name="control.learn_lead" valueReference="805" description="hinf-2dof-learn: lead n of the learning law, steps (the error of step i+n corrects the duty of step i)" causality="parameter" variability="fixed">
      <Integer min="0" max="200" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="control.learn_q_sigma" valueReference="806" description="hinf-2dof-learn: standard deviation σ of the zero-phase Gaussian Q-filter (0 = none; −3 dB at √(ln 2)/(2πσ))" causality="parameter" variability="fixed">
      <Real unit="s" min="0" max="0.1" start="0.01"/>
    </ScalarVariable>
    <ScalarVariable name="reference.source" valueReference="500" description="Reference flow: lung-model or replay" causality="parameter" variability="fixed">
      <String start="lung-model"/>
    </ScalarVariable>
    <ScalarVariable name="reference.replay_file" valueReference="501" description="Recorded flow CSV (time s, flow); absolute, or relative to the FMU resources / the config file" causality="parameter" variability="fixed">
      <String start=""/>
    </ScalarVariable>
    <ScalarVariable name="reference.replay_lpm" valueReference="502" description="The replay file&apos;s flow column is in L/min (else L/s)" causality="parameter" variability="fixed">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="reference.replay_scale" valueReference="503" description="Scale applied to the recorded flow (paper: 1/3)" causality="parameter" variability="fixed">
      <Real unit="1" min="0.001" max="100" start="0.3333333333333333"/>
    </ScalarVariable>
    <ScalarVariable name="reference.replay_start" valueReference="504" description="Start of the replayed window in the recording" causality="parameter" variability="fixed">
      <Real unit="s" min="0" max="1e7" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="reference.replay_length" valueReference="505" description="Length of the replayed window (0 = to the end)" causality="parameter" variability="fixed">
      <Real unit="s" min="0" max="1e7" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="reference.h_ref" valueReference="507" description="Plate height set-point h* (inside the working range); setting it replaces reference.h_schedule, the configuration&apos;s list of (time, h*) set-points, by this one value from now on" causality="parameter" variability="tunable">
      <Real unit="mm" min="0" max="200" start="16.6"/>
    </ScalarVariable>
    <ScalarVariable name="reference.p_aw_max" valueReference="508" description="Highest airway pressure the ventilator will apply, for the volume check before the run (0 = only sim.p_aw)" causality="parameter" variability="fixed">
      <Real unit="hPa" min="0" max="200" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="reference.vt_set" valueReference="511" description="A volume-controlled ventilator&apos;s set tidal volume, for the volume check before the run: it applies the pressure (at most reference.p_aw_max) that delivers this volume (0 = pressure-controlled or none)" causality="parameter" variability="fixed">
      <Real unit="L" min="0" max="5" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="reference.volume_check" valueReference="510" description="Refuse before the run a patient whose volume excursion exceeds the rig&apos;s (off: run, and the rig reports its end stops)" causality="parameter" variability="fixed">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="reference.placement" valueReference="509" description="Plate placement: fixed (sim.h_start, h_schedule) or auto (start height and h* from the expected excursion)" causality="parameter" variability="fixed">
      <String start="fixed"/>
    </ScalarVariable>
    <ScalarVariable name="reference.replay_loop" valueReference="506" description="Start the replay again at the end of the window" causality="parameter" variability="fixed">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="sim.ts" valueReference="600" description="Control and integration step Ts" causality="parameter" variability="fixed">
      <Real unit="s" min="0.0001" max="0.01" start="0.001"/>
    </ScalarVariable>
    <ScalarVariable name="sim.h_start" valueReference="603" description="Initial plate height (0 = at the first set-point h*)" causality="parameter" variability="fixed">
      <Real unit="mm" min="0" max="200" start="0"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies=""/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="7" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies=""/>
      <Unknown index="10" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="11" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="12" dependencies=""/>
      <Unknown index="13" dependencies=""/>
      <Unknown index="14" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="15" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="16" dependencies=""/>
      <Unknown index="17" dependencies=""/>
      <Unknown index="18" dependencies=""/>
      <Unknown index="19" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="20" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="21" dependencies=""/>
      <Unknown index="22" dependencies=""/>
      <Unknown index="23" dependencies=""/>
      <Unknown index="24" dependencies=""/>
      <Unknown index="25" dependencies=""/>
      <Unknown index="26" dependencies=""/>
      <Unknown index="27" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="28" dependencies=""/>
      <Unknown index="29" dependencies=""/>
      <Unknown index="30" dependencies=""/>
      <Unknown index="31" dependencies=""/>
      <Unknown index="32" dependencies=""/>
      <Unknown index="33" dependencies=""/>
      <Unknown index="34" dependencies=""/>
      <Unknown index="35" dependencies=""/>
      <Unknown index="36" dependencies=""/>
      <Unknown index="37" dependencies=""/>
      <Unknown index="38" dependencies=""/>
      <Unknown index="39" dependencies=""/>
      <Unknown index="40" dependencies=""/>
      <Unknown index="41" dependencies=""/>
      <Unknown index="42" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="3" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="4" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="5" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="6" dependencies="1 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="7" dependencies="1 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="8" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="9" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="10" dependencies="1 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="11" dependencies="1 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="12" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="13" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="14" dependencies="1 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="15" dependencies="1 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="16" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="17" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="18" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="19" dependencies="1 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="20" dependencies="1 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="21" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="22" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="23" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="24" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="25" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="26" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="27" dependencies="1 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="28" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="29" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="30" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="31" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="32" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="33" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="34" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="35" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="36" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="37" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="38" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="39" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="40" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="41" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="42" dependencies="43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76 77 78 79 80 81 82 83 84 85 86 87 88 89 90 91 92 93 94 95 96 97 98 99 100 101 102 103 104 105 106 107 108 109 110 111 112 113 114 115 116 117 118 119 120 121 122 123 124 125 126 127 128 129 130 131 132 133 134 135 136 137 138 139 140 141 142 143 144 145 146 147 148 149 150 151 152 153 154 155 156 157" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
