//! Organization plug-in: the Organizer trait, force-based formation synthesis (ALPSO), negotiation, grid navigation, geometric baseline.
