//! The training config reader on arbitrary text: never a panic; a file that parses and validates
//! serialises and reads back to the same configuration.
#![no_main]
use acc_train::config::TrainConfig;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(cfg) = TrainConfig::from_toml(text) else { return };
    if cfg.validate().is_ok() {
        let again = TrainConfig::from_toml(&cfg.to_toml()).expect("a written config reads back");
        assert_eq!(again, cfg, "config changed in a round trip");
    }
});
