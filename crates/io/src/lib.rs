//! pss-io. TO BE WRITTEN by the io helper.
