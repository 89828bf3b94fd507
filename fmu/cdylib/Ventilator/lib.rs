//! libVentilator.so: the FMI 2.0 Co-Simulation exports of the reference ventilator.
#![allow(non_snake_case)] // the library must be called Ventilator (FMI model identifier)
testlung_fmu::export_fmi2!(testlung_fmu::models::ventilator::Ventilator);
