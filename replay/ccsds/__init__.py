"""CCSDS attitude data messages: KVN, attitude types, AEM and APM, read and written; imports no other wing."""
