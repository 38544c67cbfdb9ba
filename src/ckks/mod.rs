//! RNS-CKKS: parameters, encoder, keys, encryption, evaluation, wire format.
