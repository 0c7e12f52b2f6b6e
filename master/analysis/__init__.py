"""Pure functions on recorded signals: measures, site response, statistics, identification."""
