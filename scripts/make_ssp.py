#!/usr/bin/env python3
"""Pack examples/vent_lung.ssp: an SSP 1.0 system of Ventilator.fmu and TestLung.fmu.

SystemStructure.ssd (written here) declares the two components with their
ports in the FMUs' units and the three connections Ventilator.p_aw →
TestLung.p_aw (hPa), TestLung.flow → Ventilator.flow (L/s) and
Ventilator.phase → TestLung.ventilator_phase (Integer, 1 inspiration, for
the lung's on-line analysis with monitor.breath_segment = "phase"); the FMUs
are copied into resources/. Standard library only.

    python3 scripts/make_ssp.py [--fmu-dir target/fmu] [--out examples/vent_lung.ssp]
"""

import argparse
import pathlib
import sys
import zipfile

ROOT = pathlib.Path(__file__).resolve().parents[1]

SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" version="1.0" name="vent_lung">
  <ssd:System name="vent_lung" description="The testlung reference ventilator coupled to the mechatronic test lung">
    <ssd:Elements>
      <ssd:Component name="Ventilator" type="application/x-fmu-sharedlibrary" source="resources/Ventilator.fmu">
        <ssd:Connectors>
          <ssd:Connector name="flow" kind="input"><ssc:Real unit="L/s"/></ssd:Connector>
          <ssd:Connector name="p_aw" kind="output"><ssc:Real unit="hPa"/></ssd:Connector>
          <ssd:Connector name="phase" kind="output"><ssc:Integer/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="TestLung" type="application/x-fmu-sharedlibrary" source="resources/TestLung.fmu">
        <ssd:Connectors>
          <ssd:Connector name="p_aw" kind="input"><ssc:Real unit="hPa"/></ssd:Connector>
          <ssd:Connector name="ventilator_phase" kind="input"><ssc:Integer/></ssd:Connector>
          <ssd:Connector name="flow" kind="output"><ssc:Real unit="L/s"/></ssd:Connector>
          <ssd:Connector name="volume" kind="output"><ssc:Real unit="L"/></ssd:Connector>
          <ssd:Connector name="p_mus" kind="output"><ssc:Real unit="hPa"/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="Ventilator" startConnector="p_aw" endElement="TestLung" endConnector="p_aw"/>
      <ssd:Connection startElement="TestLung" startConnector="flow" endElement="Ventilator" endConnector="flow"/>
      <ssd:Connection startElement="Ventilator" startConnector="phase" endElement="TestLung" endConnector="ventilator_phase"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:Units>
    <ssc:Unit name="hPa"><ssc:BaseUnit kg="1" m="-1" s="-2" factor="100"/></ssc:Unit>
    <ssc:Unit name="L/s"><ssc:BaseUnit m="3" s="-1" factor="0.001"/></ssc:Unit>
    <ssc:Unit name="L"><ssc:BaseUnit m="3" factor="0.001"/></ssc:Unit>
  </ssd:Units>
  <ssd:DefaultExperiment startTime="0" stopTime="30"/>
</ssd:SystemStructureDescription>
"""


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fmu-dir", default=str(ROOT / "target" / "fmu"))
    ap.add_argument("--out", default=str(ROOT / "examples" / "vent_lung.ssp"))
    a = ap.parse_args()
    fmus = {m: pathlib.Path(a.fmu_dir) / f"{m}.fmu" for m in ("Ventilator", "TestLung")}
    for m, p in fmus.items():
        if not p.is_file():
            sys.exit(f"{p} not found: build it with scripts/build_fmu.sh")
    out = pathlib.Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", SSD)
        for m, p in fmus.items():
            z.write(p, f"resources/{m}.fmu")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
