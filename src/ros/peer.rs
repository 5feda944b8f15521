//! The other side of the wire: typed publishers and subscriptions on
//! resolved topic names, for the stand-in robot, `hexnav play` and tests.
