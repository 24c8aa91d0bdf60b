<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="TypesProbe3" instantiationToken="{6a4c1e52-typesprobe3-0001}"
  description="Master test FMU: every FMI 3 integer type, Float32, String, Binary, an array with a structural parameter, termination">
  <CoSimulation modelIdentifier="TypesProbe3" canHandleVariableCommunicationStepSize="true" hasEventMode="false"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="0.5" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Int8 name="Int8_in" valueReference="1" causality="input" variability="discrete" start="0"/>
    <UInt8 name="UInt8_in" valueReference="2" causality="input" variability="discrete" start="0"/>
    <Int16 name="Int16_in" valueReference="3" causality="input" variability="discrete" start="0"/>
    <UInt16 name="UInt16_in" valueReference="4" causality="input" variability="discrete" start="0"/>
    <Int32 name="Int32_in" valueReference="5" causality="input" variability="discrete" start="0"/>
    <UInt32 name="UInt32_in" valueReference="6" causality="input" variability="discrete" start="0"/>
    <Int64 name="Int64_in" valueReference="7" causality="input" variability="discrete" start="0"/>
    <UInt64 name="UInt64_in" valueReference="8" causality="input" variability="discrete" start="0"/>
    <Int8 name="Int8_out" valueReference="11" causality="output" variability="discrete"/>
    <UInt8 name="UInt8_out" valueReference="12" causality="output" variability="discrete"/>
    <Int16 name="Int16_out" valueReference="13" causality="output" variability="discrete"/>
    <UInt16 name="UInt16_out" valueReference="14" causality="output" variability="discrete"/>
    <Int32 name="Int32_out" valueReference="15" causality="output" variability="discrete"/>
    <UInt32 name="UInt32_out" valueReference="16" causality="output" variability="discrete"/>
    <Int64 name="Int64_out" valueReference="17" causality="output" variability="discrete"/>
    <UInt64 name="UInt64_out" valueReference="18" causality="output" variability="discrete"/>
    <Float32 name="Float32_in" valueReference="21" causality="input" start="0"/>
    <Float32 name="Float32_out" valueReference="22" causality="output"/>
    <Float64 name="counter" valueReference="23" causality="output" variability="discrete" description="number of steps k"/>
    <String name="label" valueReference="24" causality="output" variability="discrete" description="step k"/>
    <Binary name="blob" valueReference="25" causality="output" variability="discrete" description="{k mod 256, 0xAB, 0x00}"/>
    <Float64 name="stop_at" valueReference="26" causality="parameter" variability="fixed" start="1e300" unit="s" description="the FMU asks to terminate once t reaches this"/>
    <UInt64 name="n" valueReference="27" causality="structuralParameter" variability="fixed" start="3" min="1" max="16" description="size of y"/>
    <Float64 name="y" valueReference="28" causality="output" variability="discrete" description="y[i] = (i + 1) k">
      <Dimension valueReference="27"/>
    </Float64>
    <String name="text_in" valueReference="30" causality="input" variability="discrete">
      <Start value="none"/>
    </String>
    <String name="text_out" valueReference="31" causality="output" variability="discrete" description="text_in"/>
    <Binary name="blob_in" valueReference="32" causality="input" variability="discrete" maxSize="64" description="empty at start">
      <Start value=""/>
    </Binary>
    <Binary name="blob_out" valueReference="33" causality="output" variability="discrete" description="blob_in"/>
    <Float64 name="discard_at" valueReference="34" causality="parameter" variability="fixed" start="1e300" unit="s" description="doStep returns Discard with terminateSimulation at (or inside the step reaching) this time"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="11" dependencies="1"/>
    <Output valueReference="12" dependencies="2"/>
    <Output valueReference="13" dependencies="3"/>
    <Output valueReference="14" dependencies="4"/>
    <Output valueReference="15" dependencies="5"/>
    <Output valueReference="16" dependencies="6"/>
    <Output valueReference="17" dependencies="7"/>
    <Output valueReference="18" dependencies="8"/>
    <Output valueReference="22" dependencies="21"/>
    <Output valueReference="23" dependencies=""/>
    <Output valueReference="24" dependencies=""/>
    <Output valueReference="25" dependencies=""/>
    <Output valueReference="28" dependencies=""/>
    <Output valueReference="31" dependencies="30"/>
    <Output valueReference="33" dependencies="32"/>
    <InitialUnknown valueReference="11" dependencies="1"/>
    <InitialUnknown valueReference="12" dependencies="2"/>
    <InitialUnknown valueReference="13" dependencies="3"/>
    <InitialUnknown valueReference="14" dependencies="4"/>
    <InitialUnknown valueReference="15" dependencies="5"/>
    <InitialUnknown valueReference="16" dependencies="6"/>
    <InitialUnknown valueReference="17" dependencies="7"/>
    <InitialUnknown valueReference="18" dependencies="8"/>
    <InitialUnknown valueReference="22" dependencies="21"/>
    <InitialUnknown valueReference="23" dependencies=""/>
    <InitialUnknown valueReference="24" dependencies=""/>
    <InitialUnknown valueReference="25" dependencies=""/>
    <InitialUnknown valueReference="28" dependencies=""/>
    <InitialUnknown valueReference="31" dependencies="30"/>
    <InitialUnknown valueReference="33" dependencies="32"/>
  </ModelStructure>
</fmiModelDescription>
