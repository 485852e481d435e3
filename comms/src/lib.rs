//! Communication: message types, the Bus trait, the in-process bus and the LCM transport.
