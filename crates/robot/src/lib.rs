//! The real robot (paper section 4): filled by the robot issue.
