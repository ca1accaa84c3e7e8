fn main() { println!("msenv"); }
