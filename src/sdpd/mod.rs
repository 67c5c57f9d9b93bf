//! SDPD engine shared by both scales.
