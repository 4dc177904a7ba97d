# examples are added by later steps
