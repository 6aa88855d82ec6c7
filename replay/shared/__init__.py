"""Value types every wing shares: events and their severities, marmotte's custom message types; imports no other wing."""
