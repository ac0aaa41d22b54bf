use super::*;

#[test]
fn specs_are_checked_flag_by_flag() {
    let ok = ExternalSpec::new(Program::Exec("python3 x.py".into()));
    assert!(ok.validate().is_ok());
    let mut bad = ok.clone();
    bad.reply_timeout_s = 0.0;
    assert!(bad.validate().unwrap_err().contains("--reply-timeout"));
    let mut bad = ok.clone();
    bad.realtime_latency_s = Some(-0.1);
    assert!(bad.validate().unwrap_err().contains("--link-latency"));
    let bad = ExternalSpec::new(Program::Exec("'open".into()));
    assert!(bad.validate().unwrap_err().contains("unclosed"));
    let bad = ExternalSpec::new(Program::Connect("localhost".into()));
    assert!(bad.validate().unwrap_err().contains("HOST:PORT"));
    for port in ["99999", "0", "http", ""] {
        let bad = ExternalSpec::new(Program::Connect(format!("127.0.0.1:{port}")));
        assert!(bad.validate().unwrap_err().contains("1 to 65535"), "{port}");
    }
    let ipv6 = ExternalSpec::new(Program::Connect("[::1]:5555".into()));
    assert!(ipv6.validate().is_ok());
}

#[test]
fn state_labels_are_kept_once_and_bounded() {
    let labels = StateLabels::default();
    let a = labels.get("surge");
    assert!(std::ptr::eq(a, labels.get("surge")));
    assert_eq!(labels.get("not ok"), "external");
    for k in 0..100 {
        labels.get(&format!("s{k}"));
    }
    assert_eq!(labels.get("one-too-many"), "external");
}
