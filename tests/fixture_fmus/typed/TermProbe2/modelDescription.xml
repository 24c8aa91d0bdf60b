<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="TermProbe2" guid="{0d3f9b7a-termprobe2-0001}"
  description="Master test FMU: ends the simulation with Discard + fmi2Terminated before stop_at" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="TermProbe2" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.25"/>
  <ModelVariables>
    <ScalarVariable name="stop_at" valueReference="1" causality="parameter" variability="fixed" initial="exact">
      <Real start="1e300" unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="counter" valueReference="2" causality="output" variability="discrete" initial="exact">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="n_in" valueReference="3" causality="input" variability="discrete">
      <Integer start="0"/>
    </ScalarVariable>
    <ScalarVariable name="n_out" valueReference="4" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="label" valueReference="5" causality="output" variability="discrete" initial="exact">
      <String start="k=0"/>
    </ScalarVariable>
    <ScalarVariable name="finish_step" valueReference="6" causality="parameter" variability="fixed" initial="exact"
      description="1: the step that passes stop_at is completed before the FMU reports it terminated">
      <Integer start="0"/>
    </ScalarVariable>
    <ScalarVariable name="text_in" valueReference="7" causality="input" variability="discrete">
      <String start=""/>
    </ScalarVariable>
    <ScalarVariable name="text_out" valueReference="8" causality="output" variability="discrete" initial="calculated"
      description="text_in">
      <String/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
      <Unknown index="4" dependencies="3"/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="8" dependencies="7"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="4" dependencies="3"/>
      <Unknown index="8" dependencies="7"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
